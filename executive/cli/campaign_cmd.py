"""``chargehand campaign``: run one mission over many seeds and report the success rate.

The mission (with its overrides, every ``--randomize`` range at both ends and every fault) is
checked once, before any run. Each trial (a seed, at most one fault, the values drawn for the
seed) runs in a worker process with its own backend (for the simulation: its own randomized
scene), optionally writing one recording per trial. The report lists every trial's outcome,
failing state and figures, the success rate with a 95% Wilson interval, failures by state and
reason, and per fault the safe endings. ``-o DIR`` keeps all of it in a folder a rerun resumes
(:mod:`executive.campaign.results`), with trials.parquet, figures and report.html
(:mod:`executive.campaign.report`). Progress goes to stderr (:mod:`executive.campaign.progress`).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from executive.campaign.progress import Progress
from executive.campaign.results import ResultsDir, is_safe, summarize, wilson_interval
from executive.campaign.stats import phase_names
from executive.campaign.trials import MAX_SEED, MAX_SEEDS, Trial, parse_randomize, parse_seeds, plan
from executive.campaign.worker import init_worker, not_run, run_trial
from executive.cli.campaign_engine import add_engine_args, check_engine, run_on_ray
from executive.cli.commands import add_override_args, overrides_of
from executive.cli.fault_args import add_fault_args
from executive.cli.interrupts import INTERRUPTS
from executive.errors import ChargehandError
from executive.exitcodes import ExitCode
from executive.fault_load import load_with_faults
from executive.faults import parse_faults
from executive.load import load_mission
from executive.registry import load_backends, load_skills

__all__ = ["MAX_SEED", "MAX_SEEDS", "CampaignCommand", "parse_seeds", "run_trial", "wilson_interval"]


class CampaignCommand:
    name = "campaign"
    help = "run a mission over many seeds (randomized scenes) and report the success rate"
    description = ("Check a mission once, then run it for every seed in worker processes and\n"
                   "report each outcome, the failing states and the success rate.\n\nexamples:\n"
                   "  chargehand campaign missions/ev_charging.yaml --seeds 0:20\n"
                   "  chargehand campaign missions/ev_charging.yaml --seeds 0:200 --jobs 2 --json > c.json\n"
                   "  chargehand campaign missions/ev_charging.yaml --seeds 3,17 --rrd-dir runs/campaign\n"
                   "  chargehand campaign missions/ev_charging.yaml --seeds 0:50 -o runs/c1 "
                   "--randomize open_cover.touch.params.force_threshold_n=4:7\n"
                   "  chargehand campaign missions/ev_charging.yaml --seeds 0:3 --faults camera_blackout,cover_jammed")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("mission", metavar="MISSION.yaml")
        parser.add_argument("--seeds", default="0:20", help="START:STOP (stop excluded) or a comma list (default 0:20)")
        parser.add_argument("--jobs", type=int, default=max(1, (mp.cpu_count() or 1)), help="worker processes")
        parser.add_argument("--rrd-dir", help="write one recording per trial in this folder")
        parser.add_argument("--json", action="store_true", help="print the report as JSON")
        parser.add_argument("--randomize", action="append", default=[], metavar="KEY.PATH=LOW:HIGH",
                            help="draw KEY uniformly in [LOW, HIGH] for each seed (repeatable; integers when "
                                 "both ends are), e.g. --randomize open_cover.touch.params.force_threshold_n=4:7")
        parser.add_argument("-o", "--output", metavar="DIR", help="results folder: trials.csv, summary.json, the "
                            "recordings of failed trials; a rerun into it skips the finished trials")
        add_override_args(parser)
        add_fault_args(parser)
        add_engine_args(parser)

    def run(self, args: argparse.Namespace) -> int:
        check_engine(args)  # before anything else: a missing Ray is exit 2 with the pip line
        seeds = parse_seeds(args.seeds)
        if args.jobs < 1:
            raise ChargehandError(f"--jobs: expected at least 1, found {args.jobs}")
        overrides = overrides_of(args)
        ranges = parse_randomize(args.randomize)
        labels = [s.label for s in parse_faults(args.faults)]
        skills, backends = load_skills(), load_backends()
        mission = load_mission(args.mission, skills, backends, overrides)  # all checks, before any run
        args.mission_sha256 = mission.text_sha256  # of the text just checked; every trial compares its file
        for r in ranges:  # validated like --set, at both ends of the range
            for end in (r.low, r.high):
                value = int(end) if r.integer else end
                load_mission(args.mission, skills, backends, [*overrides, (f"--randomize {r.key}={r.low:g}:"
                                                                           f"{r.high:g}", f"{r.key}={value}")])
        for label in labels:
            load_with_faults(args.mission, overrides, [label], skills, backends)
        trials = plan(seeds, labels, ranges)
        results = None
        if args.output:
            config = {"mission": str(Path(args.mission).resolve()), "mission_sha256": args.mission_sha256,
                      **({"preset": args.preset} if args.preset else {}), "set": list(args.overrides),
                      "backend": args.backend or "", "randomize": sorted(args.randomize), "faults": labels}
            results = ResultsDir(args.output, config, [r.key for r in ranges], [r.key for r in ranges if r.integer],
                                 phase_names(mission.root))
            finished = results.finished_keys()
            if finished and not args.json:
                print(f"{args.output}: {len(finished)} trials already done; running the other "
                      f"{sum(1 for t in trials if t.key not in finished)}")
            todo = [t for t in trials if t.key not in finished]
        else:
            todo = trials
        self._t0 = time.time()
        self._mission = mission.name
        self._progress = Progress(len(trials), results.done if results is not None else ())
        rows = self._run_trials(args, overrides, todo, mission.name, results) if todo else []
        return self._report(args, trials, todo, rows, results)

    def _report(self, args: argparse.Namespace, trials: list[Trial], todo: list[Trial], rows: list[dict[str, Any]],
                results: ResultsDir | None) -> int:
        self._progress.close()
        interrupted = INTERRUPTS.interrupted
        finished = [r for r in rows if not (interrupted and r["outcome"] in ("not_run", "preempted"))]
        done_keys = {(r["seed"], r["fault"]) for r in finished}
        unfinished = sorted({t.seed for t in todo if t.key not in done_keys})
        if results is not None:
            finished = list(results.done)
        rows = sorted(finished, key=lambda r: (r["fault"], r["seed"]))
        summary = summarize(rows, len(trials))
        report = {"mission": args.mission, **summary, "wall_time_s": round(time.time() - self._t0, 1),
                  "interrupted": interrupted, "unfinished_seeds": unfinished, "seeds": rows}
        page = None
        if results is not None:
            results.write_summary({k: v for k, v in report.items() if k != "seeds"})
            page = self._publish(args, results, report)
        if args.json:
            print(json.dumps(report, indent=2))
        else:
            self._print(report, len(trials))
            if page is not None:
                print(f"results in {args.output}: trials.csv, trials.parquet, summary.json, figures/; open {page}")
        if interrupted:
            return ExitCode.PREEMPTED
        return ExitCode.SUCCEEDED if summary["succeeded"] == len(rows) else ExitCode.FAILED

    @staticmethod
    def _print(report: dict[str, Any], asked: int) -> None:
        low, high = report["wilson95"]
        print(f"\n{report['succeeded']} of {report['runs']} succeeded ({100 * report['success_rate']:.1f}%, 95% "
              f"interval {100 * low:.1f}-{100 * high:.1f}%) in {report['wall_time_s']} s wall")
        for state, count in report["failures_by_state"].items():
            print(f"  {count} x {state}")
        for fault, c in report["faults"].items():
            print(f"  fault {fault}: {c['safe']} of {c['trials']} ended safe ({c['succeeded']} succeeded)")
        unfinished = report["unfinished_seeds"]
        if unfinished:
            listed = ", ".join(map(str, unfinished[:20])) + (" ..." if len(unfinished) > 20 else "")
            print(f"interrupted: {len(unfinished)} of {asked} seeds did not finish: {listed}")

    def _publish(self, args: argparse.Namespace, results: ResultsDir, report: dict[str, Any]) -> Path | None:
        """Figures and report.html into the folder (returns the page); a failure to write them
        is said on stderr, and the campaign's exit code stays the trials'."""
        from executive.campaign.report import publish

        def rrd_of(row: dict[str, Any]) -> Path | None:
            path = self._rrd_path(args, self._mission, Trial(int(row["seed"]), str(row.get("fault") or "")), results)
            return Path(path) if path else None

        try:
            page = publish(results, {k: v for k, v in report.items() if k != "seeds"}, self._mission, rrd_of)
        except (OSError, ImportError, ValueError) as exc:
            print(f"chargehand: {args.output}: figures and report.html not written: {type(exc).__name__}: {exc}",
                  file=sys.stderr)
            return None
        return page

    def _rrd_path(self, args: argparse.Namespace, mission: str, trial: Trial, results: ResultsDir | None
                  ) -> str | None:
        if args.rrd_dir:
            return str(Path(args.rrd_dir) / f"{mission}-{trial.name}.rrd")
        if results is not None:
            return str(results.rrd_path(mission, trial.name))
        return None

    def _finished(self, args: argparse.Namespace, row: dict[str, Any], rrd: str | None,
                  results: ResultsDir | None) -> None:
        """Book one ended trial: its safety verdict, the folder's row, its recording kept only
        when it failed (unless ``--rrd-dir`` keeps them all)."""
        row["safe"] = is_safe(row)
        if results is not None and row["outcome"] not in ("not_run",) and not (
                INTERRUPTS.interrupted and row["outcome"] == "preempted"):
            if rrd and not args.rrd_dir and int(row["exit_code"]) == 0:
                Path(rrd).unlink(missing_ok=True)
            results.append(row)
        if row["outcome"] != "not_run" and not (INTERRUPTS.interrupted and row["outcome"] == "preempted"):
            self._progress.update(row)
        if not args.json and row["outcome"] != "not_run":
            fault = f" [{row['fault']}]" if row["fault"] else ""
            self._progress.write(f"seed {row['seed']:5d}{fault}: {row['outcome']:10s} {row['failed_state']} "
                                 f"{str(row['failure'])[:100]}".rstrip())

    def _run_trials(self, args: argparse.Namespace, overrides: list[str | tuple[str, str]], trials: list[Trial],
                    mission: str, results: ResultsDir | None) -> list[dict[str, Any]]:
        """Run every trial in worker processes; on a signal, stop starting new ones and preempt
        the running ones (a second signal stops them hard). Blocks until all have ended."""
        if args.engine == "ray":
            return run_on_ray(args, overrides, trials, [self._rrd_path(args, mission, t, results) for t in trials],
                              lambda t, row, rrd: self._finished(args, row, rrd, results))
        rows: list[dict[str, Any]] = []
        context = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        preempt, hard = context.Event(), context.Event()
        with ProcessPoolExecutor(max_workers=min(args.jobs, len(trials)), mp_context=context,
                                 initializer=init_worker, initargs=(preempt, hard)) as pool:
            futures = {}
            for t in trials:
                rrd = self._rrd_path(args, mission, t, results)
                futures[pool.submit(run_trial, args.mission, overrides, t, rrd, args.mission_sha256)] = (t, rrd)
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for future in done:
                    if future.cancelled():
                        continue
                    trial, rrd = futures[future]
                    try:
                        row = future.result()  # bounded: the future is done
                    except Exception as exc:  # a crashed worker is a failed trial, with its reason
                        row = {**not_run(trial, f"{type(exc).__name__}: {exc}"), "outcome": "error", "exit_code": 4}
                    rows.append(row)
                    self._finished(args, row, rrd, results)
                if INTERRUPTS.interrupted and not preempt.is_set():
                    preempt.set()
                    for future in pending:
                        future.cancel()
                    self._progress.write("chargehand: campaign interrupted; preempting the running trials", sys.stderr)
                if INTERRUPTS.count > 1 and not hard.is_set():
                    hard.set()
        return rows
