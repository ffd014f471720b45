"""The ``ur_*`` faults (the emulator's switches as named faults) on the EV mission over one
emulator for the module: each is thrown 1 s into the run (the arm moving onto the port axis);
the run ends with the documented exit code and the cause named, the arm stopped and nothing
commanding it, the recording whole. ``ur_estop`` runs last (it latches). A ur fault without
the emulator's control port is refused before anything moves."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.executive.helpers import rrd_verify
from tests.ur.conftest import CHARGEHAND, REPO, TEST_HZ, EmulatorProcess, start_emulator, wait_until
from tests.ur.test_faults import arm_speed
from tests.ur.test_missions import run_mission

pytestmark = [pytest.mark.sim, pytest.mark.realtime]
MISSION = "missions/ev_charging.yaml"


@pytest.fixture(scope="module")
def emu() -> Iterator[EmulatorProcess]:
    e = start_emulator("--frequency", TEST_HZ, "--settings", MISSION, "--seed", "3", camera=True)
    yield e
    e.stop()


def _run(emu: EmulatorProcess, fault: str, tmp: Path) -> tuple[int, str, Path]:
    wait_until(lambda: not emu.status()["running"], 10, "the previous control script to end")
    rrd = tmp / f"{fault.split(':')[0]}.rrd"
    code, out = run_mission(MISSION, emu, ["--seed", "3", "--rrd", str(rrd), "--quiet", "--faults", fault, "--set",
                                           f"robot.settings.ur.emulator_control_port={emu.ports['control']}"], 80)
    return code, out, rrd


def _ended_safe(emu: EmulatorProcess, rrd: Path, out: str) -> None:
    wait_until(lambda: not emu.status()["running"], 10, "the control script to end")  # nothing commands the arm
    # a stall outlasts the run (detected within a few periods, the run then ends in well under
    # its 2 s): the independent reading of the arm needs the stream back
    wait_until(lambda: not emu.status()["rtde_stalled"], 5, "the RTDE stall to end")
    wait_until(lambda: arm_speed(emu) < 1e-3, 5, "the arm to stand still")
    verified = rrd_verify(rrd)
    assert verified.returncode == 0, verified.stdout + verified.stderr
    assert "Traceback" not in out
    left = subprocess.run(["pgrep", "-f", f"chargehand run {MISSION} --backend ur --host {emu.host}"],
                          capture_output=True, text=True)
    assert left.returncode == 1, f"a run is still there: {left.stdout}"


@pytest.mark.timeout_s(100)
def test_ur_protective_stop_fails_the_state_and_the_mission_retracts(emu: EmulatorProcess, tmp_path: Path):
    t0 = time.monotonic()
    code, out, rrd = _run(emu, "ur_protective_stop:at_s=1", tmp_path)
    assert code == 1, out[-3000:]
    assert "failing state: open_cover/" in out and "protective stop" in out, out[-3000:]
    assert "faults: ur_protective_stop at 1 s: protective stop" in out
    assert "protective stop unlocked" in emu.log()  # recovered after 5 s, then the recovery path ran
    _ended_safe(emu, rrd, out)
    assert time.monotonic() - t0 < 90


@pytest.mark.timeout_s(80)
def test_ur_stall_is_a_hardware_fault(emu: EmulatorProcess, tmp_path: Path):
    code, out, rrd = _run(emu, "ur_stall:at_s=1,duration_s=2", tmp_path)
    assert code == 4, out[-3000:]
    assert "RTDE" in out and "no state from the controller" in out, out[-3000:]
    _ended_safe(emu, rrd, out)


@pytest.mark.timeout_s(80)
def test_ur_drop_is_a_lost_link(emu: EmulatorProcess, tmp_path: Path):
    code, out, rrd = _run(emu, "ur_drop:at_s=1", tmp_path)
    assert code == 4, out[-3000:]
    assert "RTDE" in out and "closed" in out, out[-3000:]
    _ended_safe(emu, rrd, out)


@pytest.mark.timeout_s(80)
def test_ur_estop_is_a_hardware_fault(emu: EmulatorProcess, tmp_path: Path):
    code, out, rrd = _run(emu, "ur_estop:at_s=1", tmp_path)
    assert code == 4, out[-3000:]
    assert "emergency stop" in out, out[-3000:]
    _ended_safe(emu, rrd, out)
    emu.fault("estop_release")


@pytest.mark.parametrize("extra, message", [
    ([], "works only against the UR emulator"),
    (["--set", "robot.settings.ur.emulator_control_port=8082", "--host", "192.168.1.10"],
     "expected the emulator on a loopback host"),
])
def test_a_ur_fault_without_the_emulator_is_refused_before_anything_moves(extra: list[str], message: str):
    proc = subprocess.run([CHARGEHAND, "run", MISSION, "--backend", "ur", "--host", "127.0.0.1", "--no-rrd",
                           "--faults", "ur_estop", *extra], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert "->" not in proc.stdout and "Traceback" not in proc.stderr
