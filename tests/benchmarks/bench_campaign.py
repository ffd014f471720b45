"""Campaign throughput: trials per minute with 1 and 2 worker processes on the mock mission.

``chargehand campaign missions/mock_demo.yaml --json`` runs N trials with ``--jobs 1`` and
``--jobs 2``; every row carries its start and end time and its worker's pid. The throughput is
measured on the trials themselves: each worker's first trial (imports, first backend) is left
out, and the rest count over the span from the first of them starting to the last ending. The
ratio 2 jobs / 1 job should be at least 1.8 on a 2-core machine with nothing else running (the
figure says more about the machine's load than about the campaign when other work shares it).

Run: ``python tests/benchmarks/bench_campaign.py [--quick]``; quick: 6 trials per setting.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _campaign(jobs: int, trials: int) -> list[dict[str, Any]]:
    proc = subprocess.run([str(BIN / "chargehand"), "campaign", "missions/mock_demo.yaml", "--seeds", f"0:{trials}",
                           "--jobs", str(jobs), "--json"], cwd=REPO, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"campaign --jobs {jobs} exited {proc.returncode}: {proc.stderr[-2000:]}")
    rows: list[dict[str, Any]] = json.loads(proc.stdout)["seeds"]
    return rows


def trials_per_minute(rows: list[dict[str, Any]]) -> float:
    """Trials per minute over the span of every trial but each worker's first."""
    first: dict[int, dict[str, Any]] = {}
    for r in sorted(rows, key=lambda r: r["started_at"]):
        first.setdefault(r["worker_pid"], r)
    warm = [r for r in rows if first[r["worker_pid"]] is not r]
    if not warm:
        return float("nan")
    span_s = max(r["ended_at"] for r in warm) - min(r["started_at"] for r in warm)
    return 60.0 * len(warm) / span_s if span_s > 0 else float("nan")


def cpu_per_trial_s(rows: list[dict[str, Any]]) -> float:
    """Mean CPU time of one trial in its worker, s (the same with 1 or 2 jobs when the
    workers do not contend for anything but the cores)."""
    return sum(float(r["cpu_time_s"]) for r in rows) / len(rows)


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    n = 6 if quick else 20
    rows1, rows2 = _campaign(1, n), _campaign(2, n)
    one, two = trials_per_minute(rows1), trials_per_minute(rows2)
    cpu1, cpu2 = cpu_per_trial_s(rows1), cpu_per_trial_s(rows2)
    print(f"mock_demo, {n} trials: {one:.1f} trials/min with 1 job, {two:.1f} with 2 jobs "
          f"(ratio {two / one:.2f}); CPU per trial {cpu1:.3f} s and {cpu2:.3f} s")
    return [("campaign trials/min, 1 job (mock_demo)", f"{one:.1f}", "-"),
            ("campaign trials/min, 2 jobs (mock_demo)", f"{two:.1f}", "-"),
            ("campaign 2 jobs / 1 job", f"{two / one:.2f}", ">= 1.8"),
            ("campaign CPU s per trial, 1 job / 2 jobs", f"{cpu1:.3f} / {cpu2:.3f}", "equal")]


if __name__ == "__main__":
    for row in main(quick="--quick" in sys.argv):
        print(" | ".join(row))
