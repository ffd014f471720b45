"""Missions on the ``ur`` backend through the CLI, against the emulator: the EV charging
mission succeeds like the simulation (same recording layout plus the link health); a
protective stop during the insertion is recovered after 5 s by the mission's recovery path
(exit 1, the failing state named); an emergency stop ends the run with exit 4."""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

import pytest

from tests.ur.conftest import CHARGEHAND, REPO, SHARED_MACHINE, TEST_HZ, EmulatorProcess, start_emulator

pytestmark = [pytest.mark.sim, pytest.mark.slow, pytest.mark.realtime]


def ur_args(emu: EmulatorProcess, camera: bool = True) -> list[str]:
    p = emu.ports
    sets = [f"robot.settings.ur.{k}_port={p[k]}" for k in ("rtde", "dashboard", "primary", "secondary")]
    sets.append("robot.settings.ur.reverse_port=0")
    sets += [f"robot.settings.ur.{k}={v}" for k, v in SHARED_MACHINE.items()]  # not what these tests test
    sets.append(f"robot.settings.ur.camera.emulator_port={p['camera']}" if camera
                else "robot.settings.ur.camera.enabled=false")
    return ["--backend", "ur", "--host", emu.host] + [a for s in sets for a in ("--set", s)]


def run_mission(mission: str, emu: EmulatorProcess, extra: list[str], timeout_s: float,
                on_line: object = None) -> tuple[int, str]:
    cmd = [CHARGEHAND, "run", mission, *ur_args(emu, camera=emu.ports.get("camera", 0) != 0), *extra]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if callable(on_line):
                on_line(line)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        code = proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError("the run did not end in time:\n" + "".join(lines[-40:])) from None
    reader.join(5)
    return code, "".join(lines)


@pytest.mark.timeout_s(170)
def test_the_ev_mission_succeeds_over_the_emulator(tmp_path: Path):
    emu = start_emulator("--frequency", TEST_HZ, "--settings", "missions/ev_charging.yaml", "--seed", "3",
                         camera=True)
    try:
        rrd = tmp_path / "ur.rrd"
        code, out = run_mission("missions/ev_charging.yaml", emu, ["--seed", "3", "--rrd", str(rrd), "--quiet"], 150)
        assert code == 0, out[-3000:]
        assert "rtde_packets" in out and "rtde_missed_periods: 0" in out
        inspect = subprocess.run([CHARGEHAND, "inspect", str(rrd), "--json"], cwd=REPO, capture_output=True,
                                 text=True, timeout=60)
        assert inspect.returncode == 0, inspect.stderr
        for entity in ("plots/link/packets", "plots/link/latency_ms", "plots/force_n", "camera/image"):
            assert entity in _entities(rrd), entity
    finally:
        emu.stop()


def _entities(rrd: Path) -> str:
    """Entity paths in a recording (the raw file holds them as text)."""
    return rrd.read_bytes().decode("latin-1")


@pytest.mark.timeout_s(170)
def test_a_protective_stop_during_insertion_is_recovered_after_5_s():
    emu = start_emulator("--frequency", TEST_HZ, "--settings", "missions/ev_charging.yaml", "--seed", "3",
                         camera=True)
    thrown: list[float] = []

    def watch(line: str) -> None:
        if not thrown and "insert/plug_in/push" in line:
            thrown.append(time.monotonic())
            threading.Timer(0.5, lambda: emu.fault("protective_stop")).start()

    try:
        code, out = run_mission("missions/ev_charging.yaml", emu, ["--seed", "3", "--no-rrd"], 150, watch)
        assert thrown, "the mission never reached the insertion:\n" + out[-3000:]
        assert code == 1, out[-3000:]
        assert "failing state: insert" in out and "protective stop" in out
        log = emu.log()
        assert "protective stop unlocked" in log and log.count("PROGRAM_chargehand_control_STARTED") == 2
    finally:
        emu.stop()


@pytest.mark.timeout_s(90)
def test_an_emergency_stop_ends_the_run_with_exit_4():
    emu = start_emulator("--frequency", TEST_HZ)
    started: list[bool] = []

    def watch(line: str) -> None:
        if not started and "touch" in line:
            started.append(True)
            threading.Timer(0.3, lambda: emu.fault("estop")).start()

    try:
        code, out = run_mission("missions/mock_demo.yaml", emu, ["--no-rrd"], 60, watch)
        assert code == 4, out[-3000:]
        assert "emergency stop" in out
    finally:
        emu.stop()
