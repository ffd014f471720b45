"""``chargehand campaign``: run one mission over many seeds and report the success rate.

The mission (with its overrides) is checked once, before any run. Each seed runs in a worker
process with its own backend (for the simulation: its own randomized scene), optionally
writing one recording per seed. The report lists every seed's outcome, failing state and
figures, and the success rate with a 95% Wilson interval.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from executive.cli.commands import add_override_args, overrides_of
from executive.cli.interrupts import INTERRUPTS
from executive.errors import ChargehandError
from executive.exitcodes import ExitCode
from executive.load import load_mission
from executive.registry import load_backends, load_skills
from executive.runner import Runner

MAX_SEEDS = 100_000
"""Most seeds one campaign runs."""
MAX_SEED = 2**32 - 1
"""Largest seed (the simulation's generators take 32-bit seeds)."""


def parse_seeds(text: str) -> list[int]:
    """``"0:20"`` (start:stop, stop excluded), ``"3,5,8"`` or ``"7"``; each seed in
    [0, 2^32), at most :data:`MAX_SEEDS` of them. Raises ChargehandError otherwise."""
    expected = f"START:STOP or a comma list of integers from 0 to {MAX_SEED}"
    if len(text) > 20 * MAX_SEEDS:
        raise ChargehandError(f"--seeds: expected at most {MAX_SEEDS} seeds, found a {len(text)}-character list")
    try:
        if ":" in text:
            start, stop = (int(v) for v in text.split(":", 1))
            if not 0 <= start <= stop <= MAX_SEED + 1:
                raise ValueError
            if stop - start > MAX_SEEDS:
                raise ChargehandError(f"--seeds: expected at most {MAX_SEEDS} seeds, found {stop - start} in '{text}'")
            seeds = list(range(start, stop))
        else:
            seeds = [int(v) for v in text.split(",") if v.strip()]
            if any(not 0 <= s <= MAX_SEED for s in seeds):
                raise ValueError
    except ValueError:
        raise ChargehandError(f"--seeds: expected {expected}, found '{text[:60]}'") from None
    if not seeds:
        raise ChargehandError(f"--seeds: '{text}' selects no seed")
    if len(seeds) > MAX_SEEDS:
        raise ChargehandError(f"--seeds: expected at most {MAX_SEEDS} seeds, found {len(seeds)}")
    return seeds


_STOP: tuple[Any, Any] | None = None  # in a worker: (preempt, hard stop) events set by the parent


def _init_worker(preempt: Any, hard: Any) -> None:
    """Workers leave signals to the parent, which forwards them through two events (so a
    terminal's Ctrl-C, sent to every process, preempts each run once, not twice)."""
    global _STOP
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    _STOP = (preempt, hard)


def _watch(runner: Runner, done: threading.Event) -> None:
    """Forward the parent's stop requests to ``runner`` until the run is ``done``."""
    if _STOP is None:
        return
    preempt, hard = _STOP
    while not done.is_set():
        if preempt.wait(0.1):
            runner.preempt()
            while not done.is_set():
                if hard.wait(0.1):
                    runner.hard_stop()
                    return
            return


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a success rate."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def run_one(mission_path: str, overrides: list[str | tuple[str, str]], seed: int,
            rrd_dir: str | None) -> dict[str, Any]:
    """Run the mission once with ``seed`` (in a worker process). Blocks for the run."""
    if _STOP is not None and _STOP[0].is_set():
        return {"seed": seed, "outcome": "not_run", "exit_code": 3, "failed_state": "", "failure": "interrupted"}
    backends = load_backends()
    mission = load_mission(mission_path, load_skills(), backends, overrides)
    name = mission.spec.robot.backend
    t0 = time.time()
    backend = backends.get(name)().create(mission.backend_settings, mission.spec.limits, seed)
    observers: list[Any] = []
    recorder = None
    try:
        if rrd_dir:
            from executive.observers.rerun_recorder import RerunRecorder

            recorder = RerunRecorder(Path(rrd_dir) / f"{mission.name}-seed{seed:04d}.rrd")
            observers.append(recorder)
        runner = Runner(mission, backend, seed=seed, observers=observers, backend_name=name)
        done = threading.Event()
        watcher = threading.Thread(target=_watch, args=(runner, done), daemon=True)
        watcher.start()
        try:
            result = runner.run()
        finally:
            done.set()
            watcher.join(1.0)
    finally:
        if recorder is not None:
            recorder.close()
        backend.close()
    return {"seed": seed, "outcome": result.outcome, "exit_code": result.exit_code,
            "failed_state": result.failed_state or "", "failure": result.failure if result.exit_code else "",
            "sim_time_s": round(result.sim_time_s, 3), "wall_time_s": round(time.time() - t0, 3),
            **{k: v for k, v in result.summary.items() if isinstance(v, (int, float, str, bool))}}


class CampaignCommand:
    name = "campaign"
    help = "run a mission over many seeds (randomized scenes) and report the success rate"
    description = ("Check a mission once, then run it for every seed in worker processes and\n"
                   "report each outcome, the failing states and the success rate.\n\nexamples:\n"
                   "  chargehand campaign missions/ev_charging.yaml --seeds 0:20\n"
                   "  chargehand campaign missions/ev_charging.yaml --seeds 0:200 --jobs 2 --json > c.json\n"
                   "  chargehand campaign missions/ev_charging.yaml --seeds 3,17 --rrd-dir runs/campaign")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("mission", metavar="MISSION.yaml")
        parser.add_argument("--seeds", default="0:20", help="START:STOP (stop excluded) or a comma list (default 0:20)")
        parser.add_argument("--jobs", type=int, default=max(1, (mp.cpu_count() or 1)), help="worker processes")
        parser.add_argument("--rrd-dir", help="write one recording per seed in this folder")
        parser.add_argument("--json", action="store_true", help="print the report as JSON")
        add_override_args(parser)

    def run(self, args: argparse.Namespace) -> int:
        seeds = parse_seeds(args.seeds)
        if args.jobs < 1:
            raise ChargehandError(f"--jobs: expected at least 1, found {args.jobs}")
        overrides = overrides_of(args)
        load_mission(args.mission, load_skills(), load_backends(), overrides)  # all checks, before any run
        rows = self._run_seeds(args, overrides, seeds)
        interrupted = INTERRUPTS.interrupted
        finished = [r for r in rows if not (interrupted and r["outcome"] in ("not_run", "preempted"))]
        unfinished = sorted(set(seeds) - {r["seed"] for r in finished})
        rows = sorted(finished, key=lambda r: r["seed"])
        t0 = self._t0
        ok = sum(1 for r in rows if r["exit_code"] == 0)
        low, high = wilson_interval(ok, len(rows))
        failures: dict[str, int] = {}
        for r in rows:
            if r["exit_code"]:
                key = f"{r['failed_state'] or r['outcome']}"
                failures[key] = failures.get(key, 0) + 1
        report = {"mission": args.mission, "asked": len(seeds), "runs": len(rows), "succeeded": ok,
                  "success_rate": ok / len(rows) if rows else 0.0, "wilson95": [low, high],
                  "failures_by_state": failures, "wall_time_s": round(time.time() - t0, 1),
                  "interrupted": interrupted, "unfinished_seeds": unfinished, "seeds": rows}
        if args.json:
            print(json.dumps(report, indent=2))
        else:
            print(f"\n{ok} of {len(rows)} succeeded ({100 * report['success_rate']:.1f}%, 95% interval "
                  f"{100 * low:.1f}-{100 * high:.1f}%) in {report['wall_time_s']} s wall")
            for state, count in sorted(failures.items(), key=lambda kv: -kv[1]):
                print(f"  {count} x {state}")
            if unfinished:
                listed = ", ".join(map(str, unfinished[:20])) + (" ..." if len(unfinished) > 20 else "")
                print(f"interrupted: {len(unfinished)} of {len(seeds)} seeds did not finish: {listed}")
        if interrupted:
            return ExitCode.PREEMPTED
        return ExitCode.SUCCEEDED if ok == len(rows) else ExitCode.FAILED

    def _run_seeds(self, args: argparse.Namespace, overrides: list[str | tuple[str, str]],
                   seeds: list[int]) -> list[dict[str, Any]]:
        """Run every seed in worker processes; on a signal, stop starting new ones and preempt
        the running ones (a second signal stops them hard). Blocks until all have ended."""
        rows: list[dict[str, Any]] = []
        self._t0 = time.time()
        context = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        preempt, hard = context.Event(), context.Event()
        with ProcessPoolExecutor(max_workers=min(args.jobs, len(seeds)), mp_context=context,
                                 initializer=_init_worker, initargs=(preempt, hard)) as pool:
            futures = {pool.submit(run_one, args.mission, overrides, s, args.rrd_dir): s for s in seeds}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for future in done:
                    if future.cancelled():
                        continue
                    seed = futures[future]
                    try:
                        row = future.result()  # bounded: the future is done
                    except Exception as exc:  # a crashed worker is a failed trial, with its reason
                        row = {"seed": seed, "outcome": "error", "exit_code": 4, "failed_state": "",
                               "failure": f"{type(exc).__name__}: {exc}"}
                    rows.append(row)
                    if not args.json and row["outcome"] != "not_run":
                        print(f"seed {row['seed']:5d}: {row['outcome']:10s} {row['failed_state']} "
                              f"{row['failure'][:100]}".rstrip(), flush=True)
                if INTERRUPTS.interrupted and not preempt.is_set():
                    preempt.set()
                    for future in pending:
                        future.cancel()
                    print("chargehand: campaign interrupted; preempting the running trials", file=sys.stderr)
                if INTERRUPTS.count > 1 and not hard.is_set():
                    hard.set()
        return rows
