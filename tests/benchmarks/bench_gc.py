"""Garbage collection in the control loop: do ``gc.freeze()`` or generation tuning remove the
cycle's p99 spikes? (issue 13)

The EV charging mission runs in-process at 500 Hz on the simulated cell (seed 123, no
recording, as fast as the machine goes) three ways, each in a fresh child process so that one
way's heap does not colour the next: Python's default collector; ``gc.freeze()`` after the
mission is loaded and the backend started (everything allocated while loading is moved out of
the collector's reach); and freeze plus a 10x higher generation-0 threshold. For each: the
collections by generation, their total and longest pause (measured with ``gc.callbacks``), and
the runner's own cycle p50/p99 (physics excluded). Printed as ratios against the default run.

Run: ``python tests/benchmarks/bench_gc.py [--quick]``; ``--quick`` compares the default with
the freeze only, over the mission's first 2 s of simulated time.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
CHILD = r'''
import gc, json, sys, time
mode, budget = sys.argv[1], float(sys.argv[2])
from executive.load import load_mission
from executive.registry import load_backends, load_skills
from executive.runner import Runner
backends = load_backends()
mission = load_mission("missions/ev_charging.yaml", load_skills(), backends, [("--rate-hz 500", "robot.rate_hz=500")])
backend = backends.get("sim")().create(mission.backend_settings, mission.spec.limits, 123)
runner = Runner(mission, backend, seed=123, backend_name="sim", time_budget_s=budget if budget > 0 else None)
pauses = {0: [], 1: [], 2: []}
started = {}
def watch(phase, info):
    if phase == "start":
        started["t"] = time.perf_counter()
    else:
        pauses[info["generation"]].append(time.perf_counter() - started.get("t", time.perf_counter()))
if mode != "default":
    gc.collect()
    gc.freeze()
if mode == "freeze+threshold":
    gc.set_threshold(7000, 10, 10)
gc.callbacks.append(watch)
result = runner.run()
gc.callbacks.remove(watch)
backend.close()
s = result.summary
print("RESULT " + json.dumps({"outcome": result.outcome, "ticks": result.ticks,
      "p50_us": s.get("control_p50_us"), "p99_us": s.get("control_p99_us"),
      "max_us": s.get("cycle_max_us"),
      "collections": {g: len(v) for g, v in pauses.items()},
      "pause_total_ms": 1000 * sum(sum(v) for v in pauses.values()),
      "pause_max_ms": 1000 * max((max(v) for v in pauses.values() if v), default=0.0)}))
'''
MODES = ("default", "freeze", "freeze+threshold")


def _run(mode: str, budget_s: float) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, mode, str(budget_s)], cwd=REPO, capture_output=True,
                          text=True, timeout=1800)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"{mode}: exit {proc.returncode}\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1][7:])


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    budget = 2.0 if quick else 0.0
    results = {mode: _run(mode, budget) for mode in (MODES[:2] if quick else MODES)}
    base = results["default"]
    rows = []
    for mode, r in results.items():
        print(f"{mode:18s} {r['outcome']:10s} {r['ticks']} ticks; collections gen0/1/2 "
              f"{r['collections']['0']}/{r['collections']['1']}/{r['collections']['2']}, pauses "
              f"{r['pause_total_ms']:.1f} ms in all, longest {r['pause_max_ms']:.2f} ms; cycle p50 "
              f"{r['p50_us']} us, p99 {r['p99_us']} us, max {r['max_us']} us")
        if mode == "default":
            rows.append(("gc pauses, default collector", f"{r['pause_total_ms']:.1f} ms, longest "
                         f"{r['pause_max_ms']:.2f} ms", "longest << 1 ms cycle p99"))
            continue
        p99 = (r["p99_us"] or 0) / max(base["p99_us"] or 1, 1)
        longest = r["pause_max_ms"] / max(base["pause_max_ms"], 1e-9)
        rows.append((f"{mode}: longest gc pause / default", f"{longest:.2f}x", ""))
        rows.append((f"{mode}: cycle p99 / default", f"{p99:.2f}x", "< 1 would justify it"))
    return rows


if __name__ == "__main__":
    for row in main(quick="--quick" in sys.argv):
        print("  ".join(row))
