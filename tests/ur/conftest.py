"""Fixtures of the ur tests: the emulator as a subprocess on its own loopback address (so the
fixed RTDE port 30004 that ur-rtde needs never collides with another suite), every other port
ephemeral; a connected driver; and a hard time bound on every test (SIGALRM)."""

from __future__ import annotations

import ctypes
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
CHARGEHAND = str(Path(sys.executable).with_name("chargehand"))
TEST_TIMEOUT_S = 90


class TestTimeout(Exception):
    pass


@pytest.fixture(autouse=True)
def _time_bound(request: pytest.FixtureRequest) -> Iterator[None]:
    """Every ur test ends within TEST_TIMEOUT_S (or its ``timeout_s`` marker), or fails."""
    marker = request.node.get_closest_marker("timeout_s")
    limit = int(marker.args[0]) if marker else TEST_TIMEOUT_S

    def _alarm(signum: int, frame: Any) -> None:
        raise TestTimeout(f"test exceeded {limit} s")

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(limit)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "timeout_s(n): hard time bound of a ur test (s)")


def loopback_host() -> str:
    """A loopback address of our own (127.0.0.0/8 is all loopback on Linux)."""
    return f"127.{random.randint(16, 250)}.{random.randint(1, 250)}.{random.randint(2, 250)}"


@dataclass
class EmulatorProcess:
    host: str
    ports: dict[str, int]
    proc: subprocess.Popen[str]
    log_path: Path

    def fault(self, kind: str, **args: Any) -> dict[str, Any]:
        query = "&".join(f"{k}={v}" for k, v in args.items())
        url = f"http://{self.host}:{self.ports['control']}/fault/{kind}" + (f"?{query}" if query else "")
        with urllib.request.urlopen(url, timeout=5) as reply:
            return dict(json.loads(reply.read()))

    def status(self) -> dict[str, Any]:
        with urllib.request.urlopen(f"http://{self.host}:{self.ports['control']}/status", timeout=5) as reply:
            return dict(json.loads(reply.read()))

    def log(self) -> str:
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)


def _end_with_parent() -> None:
    """In the emulator's child before exec (Linux): SIGTERM when the process that started it
    dies, so a test (or a benchmark script) that crashes or is killed leaves no emulator behind."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1


def start_emulator(*args: str, camera: bool = False, rtde_30004: bool = False,
                   timeout_s: float = 60.0) -> EmulatorProcess:
    """``chargehand ur-emulator`` in a subprocess; returns once it listens."""
    host = loopback_host()
    folder = Path(tempfile.mkdtemp(prefix="ur-emulator-"))
    ports_file = folder / "ports.json"
    log_path = folder / "emulator.log"
    cmd = [CHARGEHAND, "ur-emulator", "--host", host, "--ephemeral-ports", "--ports-file", str(ports_file),
           "--verbose", *args]
    if rtde_30004:
        cmd += ["--rtde-port", "30004"]
    if not camera:
        cmd.append("--no-camera")
    log = open(log_path, "w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True, cwd=REPO,
                            preexec_fn=_end_with_parent)
    deadline = time.monotonic() + timeout_s
    while not ports_file.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError(f"the emulator did not start:\n{log_path.read_text()}")
        time.sleep(0.05)
    time.sleep(0.05)
    info = json.loads(ports_file.read_text())
    return EmulatorProcess(host, {k: v for k, v in info.items() if k != "host"}, proc, log_path)


#: controller rate of the driver tests: 125 Hz (CB3 mode) keeps them robust on a loaded 2-core
#: machine; CHARGEHAND_UR_TEST_HZ=500 runs them against the e-Series mode
TEST_HZ = os.environ.get("CHARGEHAND_UR_TEST_HZ", "125")


@pytest.fixture
def emulator() -> Iterator[EmulatorProcess]:
    emu = start_emulator("--frequency", TEST_HZ)
    try:
        yield emu
    finally:
        emu.stop()


#: watchdogs for tests that are not about the watchdogs: on a shared 2-core CI machine, the
#: emulator's physics, the link process and the driver compete with everything else, and a
#: 20 ms receive timeout (3 missed periods) trips on scheduling alone. The watchdog tests
#: (test_faults.py) keep the driver's defaults.
SHARED_MACHINE = {"receive_timeout_ms": 150, "max_missed_periods": 15}


def driver_config(emu: EmulatorProcess, strict: bool = False, **overrides: Any) -> Any:
    """The driver's settings for ``emu``; ``strict``: the default watchdogs, else :data:`SHARED_MACHINE`."""
    from hardware.ur.config import UrConfig

    p = emu.ports
    kwargs: dict[str, Any] = {"host": emu.host, "rtde_port": p["rtde"], "dashboard_port": p["dashboard"],
                              "primary_port": p["primary"], "secondary_port": p["secondary"],
                              "reverse_port": 0, "rt_priority": 10}
    if not strict:
        kwargs.update(SHARED_MACHINE)
    kwargs.update(overrides)
    return UrConfig(**kwargs)


@pytest.fixture
def robot(emulator: EmulatorProcess) -> Iterator[Any]:
    from hardware.interface import SafetyLimits
    from hardware.ur.robot import UrRobot

    r = UrRobot(driver_config(emulator), SafetyLimits())
    r.connect()
    try:
        yield r
    finally:
        r.close()


def wait_motion(robot: Any, timeout_s: float = 10.0) -> Any:
    """Wait (bounded) until the robot's motion is no longer MOVING; returns the state."""
    from hardware.interface import MotionStatus

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        state = robot.state()
        if state.motion is not MotionStatus.MOVING or state.fault:
            return state
        time.sleep(0.01)
    raise AssertionError(f"motion still running after {timeout_s} s")


def wait_until(predicate: Any, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.01)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


os.environ.setdefault("PYTHONUNBUFFERED", "1")
