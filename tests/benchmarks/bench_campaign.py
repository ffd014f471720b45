"""Campaign throughput: trials per minute with 1 and 2 worker processes.

``chargehand campaign MISSION --json`` runs the trials with ``--jobs 1`` and ``--jobs 2``; every
row carries its start and end time and its worker's pid. The throughput is measured on the
trials themselves: each worker's first trial (imports, first backend) is left out, and each
worker's rate is its other trials over their span (first start to last end); the campaign's
rate is the sum of its workers' rates. (One span over all workers would count the tail, when
one worker has finished and the other runs its last trial, as contention.) The ratio 2 jobs /
1 job should be at least 1.8 on a 2-core machine with nothing else running: the figure says
more about the machine's load than about the campaign when other work shares it.

Full: the EV charging mission in the simulated cell (the trials a user runs, ~6 s of CPU
each), the same 10 seeds with each setting. Quick: the mock mission, the same 6 seeds with each setting (every code path,
seconds; its trials are too short, 0.3 s, for a stable ratio).

Run: ``python tests/benchmarks/bench_campaign.py [--quick]``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _campaign(mission: str, jobs: int, trials: int) -> list[dict[str, Any]]:
    proc = subprocess.run([str(BIN / "chargehand"), "campaign", mission, "--seeds", f"0:{trials}",
                           "--jobs", str(jobs), "--json"], cwd=REPO, capture_output=True, text=True, timeout=1800)
    if proc.returncode not in (0, 1):  # 1: some trial failed, which does not change the throughput
        raise RuntimeError(f"campaign --jobs {jobs} exited {proc.returncode}: {proc.stderr[-2000:]}")
    rows: list[dict[str, Any]] = json.loads(proc.stdout)["seeds"]
    return rows


def trials_per_minute(rows: list[dict[str, Any]]) -> float:
    """The sum over workers of each worker's rate on its trials but its first (trials/min)."""
    by_worker: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        by_worker[r["worker_pid"]].append(r)
    rate = 0.0
    for own in by_worker.values():
        warm = sorted(own, key=lambda r: r["started_at"])[1:]
        if not warm:
            continue
        span_s = max(r["ended_at"] for r in warm) - warm[0]["started_at"]
        if span_s > 0:
            rate += 60.0 * len(warm) / span_s
    return rate if rate > 0 else float("nan")


def cpu_per_trial_s(rows: list[dict[str, Any]]) -> float:
    """Mean CPU time of one trial in its worker, s (the same with 1 or 2 jobs when the
    workers do not contend for anything but the cores)."""
    return sum(float(r["cpu_time_s"]) for r in rows) / len(rows)


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    mission, per_worker = ("missions/mock_demo.yaml", 3) if quick else ("missions/ev_charging.yaml", 5)
    name = Path(mission).stem
    rows1, rows2 = _campaign(mission, 1, 2 * per_worker), _campaign(mission, 2, 2 * per_worker)  # the same seeds
    one, two = trials_per_minute(rows1), trials_per_minute(rows2)
    cpu1, cpu2 = cpu_per_trial_s(rows1), cpu_per_trial_s(rows2)
    print(f"{name}, {len(rows1)} and {len(rows2)} trials: {one:.2f} trials/min with 1 job, {two:.2f} with 2 jobs "
          f"(ratio {two / one:.2f}); CPU per trial {cpu1:.3f} s and {cpu2:.3f} s")
    return [(f"campaign trials/min, 1 job ({name})", f"{one:.2f}", "-"),
            (f"campaign trials/min, 2 jobs ({name})", f"{two:.2f}", "-"),
            ("campaign 2 jobs / 1 job", f"{two / one:.2f}", ">= 1.8"),
            ("campaign CPU s per trial, 1 job / 2 jobs", f"{cpu1:.3f} / {cpu2:.3f}", "equal")]


if __name__ == "__main__":
    for row in main(quick="--quick" in sys.argv):
        print(" | ".join(row))
