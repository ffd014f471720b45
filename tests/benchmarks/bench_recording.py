"""What the Rerun recording costs a run, and the control cycle at 125 and 500 Hz (issue 13).

Two measures, each as ratios or percentiles from runs made in this process's session (these
machines are noisy, so runs with and without the recording are interleaved and medians taken):

1. **Recording overhead**: the EV charging mission in the simulated cell (seed 123), as fast as
   the machine goes, with ``--rrd`` and with ``--no-rrd``: the ratio of median wall times, and
   the child's peak resident memory (``ru_maxrss``) with and without. Target: ratio <= 1.10.
2. **The control cycle on the wall clock**: the same mission paced in real time (``--realtime``,
   a time budget of 60 s; the mission itself ends after 25-40 s of wall time) at 125 Hz and
   500 Hz, with and without the recording, and at 500 Hz with the recording and the loop under
   ``SCHED_FIFO`` (``--rt-priority 20``): the runner's own cycle accounting, p50/p99 of the
   control cycle (physics excluded) and the deadline misses of the whole cycle (physics
   included), by the part that took most of each missed cycle and by state, read from the
   summary the command prints. Targets at 500 Hz with the recording: p50 <= 300 us,
   p99 <= 1 ms, at most 0.1% of deadlines missed.
3. **The PC side of a real cell**: the same mission at 500 Hz over the ``ur`` backend against
   the UR emulator (the simulated robot in its own process), with the recording and the loop
   under ``SCHED_FIFO`` (full mode only).

Run: ``python tests/benchmarks/bench_recording.py [--quick]`` (or ``make bench``). ``--quick``
(the test suite's mode): the mock mission, one pair of runs for (1) and a 2 s budget for each
run of (2), without the real-time variant.
"""

from __future__ import annotations

import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent / "chargehand"
MISSION = "missions/ev_charging.yaml"
QUICK_MISSION = "missions/mock_demo.yaml"  # the same code paths in seconds (the suite's mode)
SEED = "123"
RT_PRIORITY = 20
CYCLE = re.compile(r"control cycle: p50 (\d+) us, p99 (\d+) us, max (\d+) us over (\d+) cycles; (\d+) deadline misses")


def _run_rss(args: list[str]) -> tuple[float, int, str]:
    """Like :func:`_run`, with the child's peak RSS from ``wait4`` (KiB)."""
    start = time.perf_counter()
    proc = subprocess.Popen([str(BIN), "run", MISSION, "--seed", SEED, "--quiet", *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"chargehand run {' '.join(args)} exited {proc.returncode}:\n{out[-2000:]}")
    return wall, usage.ru_maxrss, out


def _cycle(out: str) -> tuple[int, int, int, int, int]:
    match = CYCLE.search(out)
    if match is None:
        raise RuntimeError(f"no control-cycle line in the run's summary:\n{out[-2000:]}")
    p50, p99, worst, cycles, misses = (int(g) for g in match.groups())
    return p50, p99, worst, cycles, misses


def overhead(pairs: int, tmp: Path) -> list[tuple[str, str, str]]:
    """Interleaved runs with and without the recording; ratio of medians and memory delta."""
    with_s, without_s, with_kib, without_kib, sizes = [], [], [], [], []
    for i in range(pairs):
        rrd = tmp / f"run-{i}.rrd"
        wall, rss, _ = _run_rss(["--no-rrd"])
        without_s.append(wall)
        without_kib.append(rss)
        wall, rss, _ = _run_rss(["--rrd", str(rrd)])
        with_s.append(wall)
        with_kib.append(rss)
        sizes.append(rrd.stat().st_size)
        rrd.unlink()
    ratio = statistics.median(with_s) / statistics.median(without_s)
    mem_mib = (statistics.median(with_kib) - statistics.median(without_kib)) / 1024
    print(f"wall with recording {statistics.median(with_s):.2f} s, without {statistics.median(without_s):.2f} s "
          f"(medians of {pairs}); peak RSS {statistics.median(with_kib) / 1024:.0f} MiB vs "
          f"{statistics.median(without_kib) / 1024:.0f} MiB; recording {statistics.median(sizes) / 2**20:.1f} MiB")
    return [("recording overhead (wall, with/without)", f"{ratio:.3f}x", "<= 1.10x"),
            ("recording memory delta (peak RSS)", f"{mem_mib:+.0f} MiB", "bounded (docs/reliability.md)")]


def cycles(budget_s: float, tmp: Path, quick: bool = False) -> list[tuple[str, str, str]]:
    """Real-time runs at 125 and 500 Hz with and without the recording (and at 500 Hz under
    SCHED_FIFO): control-cycle p50/p99, misses of the whole cycle and what took them."""
    rows = []
    variants = [(125, False, 0), (125, True, 0), (500, False, 0), (500, True, 0)]
    if not quick:
        variants.append((500, True, RT_PRIORITY))
    for rate, recorded, rt in variants:
        args = ["--realtime", "--rate-hz", str(rate), "--time-budget-s", str(budget_s)]
        args += ["--rrd", str(tmp / "cycle.rrd")] if recorded else ["--no-rrd"]
        args += ["--rt-priority", str(rt)] if rt else []
        proc = subprocess.run([str(BIN), "run", MISSION, "--seed", SEED, "--quiet", *args], cwd=REPO,
                              capture_output=True, text=True, timeout=3600)
        if proc.returncode not in (0, 1, 3) or "control cycle" not in proc.stdout:  # 1: the time budget ran out
            raise RuntimeError(f"exit {proc.returncode}:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
        p50, p99, worst, n, misses = _cycle(proc.stdout)
        label = f"{rate} Hz {'with' if recorded else 'without'} recording" + (f", SCHED_FIFO {rt}" if rt else "")
        print(f"{label}: p50 {p50} us, p99 {p99} us, max {worst} us, {misses} of {n} deadlines missed")
        for line in proc.stdout.splitlines():
            if "deadline misses by" in line or "loop_scheduling" in line:
                print("   " + line.strip())
        target = rate == 500 and recorded
        rows += [(f"cycle p50, {label}", f"{p50} us", "<= 300 us" if target else ""),
                 (f"cycle p99, {label}", f"{p99} us", "<= 1000 us" if target else ""),
                 (f"deadline misses, {label}", f"{misses} of {n} ({100 * misses / max(n, 1):.2f}%)",
                  "<= 0.1%" if target else ""),
                 (f"longest cycle, {label}", f"{worst} us", "")]
    return rows


UR_HOST = "127.0.0.77"  # a loopback address of its own: the emulator's default ports, no clash


def ur_cycles(tmp: Path) -> list[tuple[str, str, str]]:
    """The same mission at 500 Hz over the ``ur`` backend against the UR emulator (its PyBullet
    cell in its own process at SCHED_FIFO 20, as a robot's controller is another computer),
    with the recording, the loop under ``SCHED_FIFO 20``: what the PC side of a real cell costs,
    on a machine that also simulates the robot."""
    emu = subprocess.Popen([str(BIN), "ur-emulator", "--settings", MISSION, "--seed", "3", "--host", UR_HOST],
                           cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert emu.stdout is not None
        for line in emu.stdout:  # ready once it listens
            if "listening on" in line:
                break
        else:
            raise RuntimeError("the UR emulator did not start")
        proc = subprocess.run([str(BIN), "run", MISSION, "--backend", "ur", "--host", UR_HOST, "--seed", "3",
                               "--rate-hz", "500", "--rt-priority", str(RT_PRIORITY), "--quiet",
                               "--rrd", str(tmp / "ur.rrd")], cwd=REPO, capture_output=True, text=True, timeout=600)
    finally:
        emu.send_signal(signal.SIGINT)
        emu.communicate(timeout=60)
    if proc.returncode != 0 or "control cycle" not in proc.stdout:
        raise RuntimeError(f"exit {proc.returncode}:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    p50, p99, worst, n, misses = _cycle(proc.stdout)
    label = f"500 Hz ur backend vs the emulator, with recording, SCHED_FIFO {RT_PRIORITY}"
    print(f"{label}: p50 {p50} us, p99 {p99} us, max {worst} us, {misses} of {n} deadlines missed")
    for line in proc.stdout.splitlines():
        if "deadline misses by" in line:
            print("   " + line.strip())
    return [(f"cycle p50, {label}", f"{p50} us", "<= 300 us"), (f"cycle p99, {label}", f"{p99} us", "<= 1000 us"),
            (f"deadline misses, {label}", f"{misses} of {n} ({100 * misses / max(n, 1):.2f}%)", "<= 0.1%"),
            (f"longest cycle, {label}", f"{worst} us", "")]


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    global MISSION
    if quick:
        MISSION = QUICK_MISSION
    with tempfile.TemporaryDirectory() as tmp:
        rows = overhead(1 if quick else 5, Path(tmp))
        rows += cycles(2.0 if quick else 60.0, Path(tmp), quick)
        if not quick:  # the emulator's 500 Hz cell needs a core of its own for ~30 s
            rows += ur_cycles(Path(tmp))
    for name, value, target in rows:
        print(f"  {name:64s} {value:24s} {target}")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
