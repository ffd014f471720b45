"""The ur driver on loopback against the emulator at 500 Hz (e-Series mode).

- RTDE packages received vs expected over the window (10 s; quick: 2 s). Target: none missed.
- Command-to-motion latency in control periods: from a ``move_velocity`` call to the first
  RTDE package whose ``target_q`` moved (queued -> next package -> script -> controller).
- Command acknowledgement latency (the script's register 24) in control periods.
- The driver's CPU use as a fraction of one core, at rest (a consumer reading the state at
  125 Hz) and during a velocity motion (the driver's checks then wake at least every 8 ms):
  the driver's own threads in this process and its link process (per thread, from
  /proc through psutil) plus the CPU time spent inside the driver's calls (``state()``,
  ``move_velocity()``) on the consumer's thread (``time.thread_time``). The consumer's own
  loop (its sleeps and wake-ups: the executive's, not the driver's) is left out and shown
  apart: the whole process plus link process, and an idle Python loop sleeping the same way
  (the baseline). Target < 10%.

Run: ``python tests/benchmarks/bench_ur.py [--quick]`` (or ``make bench``).
"""

from __future__ import annotations

import statistics
import sys
import threading
import time
from pathlib import Path

from typing import Any

import numpy as np
import psutil

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from hardware.errors import HardwareFault
from hardware.interface import MotionStatus, SafetyLimits
from hardware.ur.robot import UrRobot
from tests.ur.conftest import driver_config, start_emulator


def _cpu(procs: list[psutil.Process]) -> float:
    total = 0.0
    for p in procs:
        t = p.cpu_times()
        total += t.user + t.system
    return total


class DriverCpu:
    """The driver's CPU time (s): its threads in this process (every thread but the
    consumer's), its link process, and the consumer thread's time inside driver calls."""

    def __init__(self, link_pid: int) -> None:
        self._me, self._link = psutil.Process(), psutil.Process(link_pid)
        self._consumer = threading.get_native_id()
        self.in_calls_s = 0.0

    def call(self, fn: Any, *args: Any) -> Any:
        """``fn(*args)`` on the consumer's thread, its CPU time counted as the driver's."""
        t0 = time.thread_time()
        try:
            return fn(*args)
        finally:
            self.in_calls_s += time.thread_time() - t0

    def threads_s(self) -> float:
        return sum(t.user_time + t.system_time for t in self._me.threads() if t.id != self._consumer)

    def link_s(self) -> float:
        t = self._link.cpu_times()
        return t.user + t.system

    def total_s(self) -> float:
        return self.threads_s() + self.link_s() + self.in_calls_s


def _idle_baseline(window_s: float) -> float:
    me = psutil.Process()
    c0, w0 = _cpu([me]), time.monotonic()
    while time.monotonic() - w0 < window_s:
        time.sleep(0.01)
    return (_cpu([me]) - c0) / (time.monotonic() - w0)


def _latency_periods(robot: UrRobot, trials: int) -> tuple[list[float], list[float]]:
    period = robot.session.period_s
    motion, acks = [], []
    for i in range(trials):
        if robot.fault:
            break
        robot.ack_latencies_s.clear()
        with robot._lock:
            q0 = robot._last.target_q.copy() if robot._last else None
        sign = 1.0 if i % 2 == 0 else -1.0
        t0 = time.monotonic()
        try:
            robot.move_velocity(np.array([0.0, 0.0, 0.01 * sign, 0, 0, 0]), 1.0)
        except HardwareFault:
            break
        seen = None
        while time.monotonic() - t0 < 1.0 and seen is None:
            with robot._lock:
                s = robot._last
            if s is not None and q0 is not None and s.received_s > t0 and np.abs(s.target_q - q0).max() > 1e-7:
                seen = s.received_s
            time.sleep(0.001)  # the sample carries its own reception time: coarse polling is exact
        if seen is not None:
            motion.append((seen - t0) / period)
        if robot.ack_latencies_s:
            acks.append(robot.ack_latencies_s[0] / period)
        time.sleep(0.05)
        if robot.fault:
            break
        robot.stop()
        deadline = time.monotonic() + 2
        while robot.state().motion is MotionStatus.MOVING and time.monotonic() < deadline:
            time.sleep(0.005)
    return motion, acks


def _cpu_moving(robot: UrRobot, procs: list[psutil.Process], driver: DriverCpu, window_s: float
                ) -> tuple[float, float]:
    """(driver, whole) CPU fractions while the arm moves up and down at 10 mm/s (0.5 s each way)."""
    c0, d0, w0 = _cpu(procs), driver.total_s(), time.monotonic()
    parts0 = (driver.threads_s(), driver.link_s(), driver.in_calls_s)
    sign = 1.0
    while time.monotonic() - w0 < window_s and not robot.fault:
        try:
            driver.call(robot.move_velocity, np.array([0.0, 0.0, 0.01 * sign, 0, 0, 0]), 0.5)
        except HardwareFault:
            break
        t1 = time.monotonic()
        while time.monotonic() - t1 < 0.5:
            driver.call(robot.state)
            time.sleep(0.008)
        sign = -sign
    wall = time.monotonic() - w0
    out = ((driver.total_s() - d0) / wall, (_cpu(procs) - c0) / wall)
    parts = [(b - a) / wall for a, b in zip(parts0, (driver.threads_s(), driver.link_s(), driver.in_calls_s),
                                            strict=True)]
    print(f"moving: driver threads {100 * parts[0]:.1f}%, link process {100 * parts[1]:.1f}%, its calls on the "
          f"consumer's thread {100 * parts[2]:.1f}% of a core")
    if not robot.fault:
        robot.stop()
        time.sleep(0.3)
    return out


def measure(quick: bool = False) -> dict[str, float]:
    window_s = 2.0 if quick else 10.0
    trials = 5 if quick else 20
    emu = start_emulator("--frequency", "500")
    robot = UrRobot(driver_config(emu), SafetyLimits())
    try:
        robot.connect()
        link = robot.session.link
        assert link is not None
        procs = [psutil.Process(), psutil.Process(link._proc.pid)]
        driver = DriverCpu(link._proc.pid)
        time.sleep(0.5)
        p0, c0, w0 = link.health.packets, _cpu(procs), time.monotonic()
        d0, c_link0 = driver.total_s(), driver.link_s()
        missed0 = link.health.missed_periods
        while time.monotonic() - w0 < window_s:
            driver.call(robot.state)  # a consumer at the executive's 125 Hz
            time.sleep(0.008)
        wall = time.monotonic() - w0
        cpu_whole = (_cpu(procs) - c0) / wall
        cpu = (driver.total_s() - d0) / wall
        cpu_link = (driver.link_s() - c_link0) / wall
        print(f"at rest: driver threads and calls {100 * (cpu - cpu_link):.1f}%, link process {100 * cpu_link:.1f}% "
              "of a core")
        packets = link.health.packets - p0
        missed = link.health.missed_periods - missed0
        cpu_moving, cpu_moving_whole = _cpu_moving(robot, procs, driver, window_s / 2)
        motion, acks = _latency_periods(robot, trials)
        status = emu.status()
        fault = robot.fault or ""
    finally:
        robot.close()
        emu.stop()
    baseline = _idle_baseline(min(window_s, 2.0))
    return {"packets": packets, "expected": wall * 500, "missed": missed, "cpu": cpu, "cpu_idle": baseline,
            "cpu_whole": cpu_whole, "cpu_moving": cpu_moving, "cpu_moving_whole": cpu_moving_whole,
            "cpu_link": cpu_link,
            "motion_p50": statistics.median(motion) if motion else float("nan"),
            "motion_max": max(motion) if motion else float("nan"),
            "ack_p50": statistics.median(acks) if acks else float("nan"),
            "window_s": wall, "emulator_late": status["late_cycles"], "emulator_overruns": status["overruns"],
            "fault": fault}


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    """Run the benchmark, print a table, return rows (name, value, target)."""
    m = measure(quick)
    rows = [
        (f"RTDE packages received / expected ({m['window_s']:.0f} s at 500 Hz)",
         f"{m['packets']:.0f} / {m['expected']:.0f} ({m['missed']:.0f} controller periods missed)", "none missed"),
        ("command-to-motion latency (control periods, p50 / max)",
         f"{m['motion_p50']:.2f} / {m['motion_max']:.2f}", "<= 2"),
        ("command acknowledged by the script (control periods, p50)", f"{m['ack_p50']:.2f}", ""),
        ("driver CPU at rest (its threads, link process, its calls) / one core",
         f"{100 * m['cpu']:.1f}% (link process {100 * m['cpu_link']:.1f}%)", "< 10%"),
        ("driver CPU during a velocity motion / one core", f"{100 * m['cpu_moving']:.1f}%", "< 10%"),
        ("whole process + link process, at rest / moving (consumer loop in)",
         f"{100 * m['cpu_whole']:.1f}% / {100 * m['cpu_moving_whole']:.1f}% (idle loop alone "
         f"{100 * m['cpu_idle']:.1f}%)", ""),
        ("emulator cycles late / overruns", f"{m['emulator_late']} / {m['emulator_overruns']}", ""),
    ]
    if m["fault"]:
        rows.append(("link fault during the run (an overloaded machine)", str(m["fault"])[:60], "none"))
    print(f"{'ur benchmark':62s} {'value':46s} target")
    for name, value, target in rows:
        print(f"{name:62s} {value:46s} {target}")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
