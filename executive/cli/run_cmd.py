"""``chargehand run``: check a mission, start its backend, run it, record it.

Nothing moves before the whole mission (and the overrides) passed every check. Ctrl-C (or
SIGTERM) sends ``preempt``: the mission's recovery path runs (e.g. retract). A second Ctrl-C
stops hard (robot stopped at once). A signal before the run starts ends the command before
anything moves. The recording is closed properly in every case (see
:mod:`executive.cli.interrupts`).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from executive.cli.commands import add_override_args, overrides_of
from executive.cli.fault_args import add_fault_args
from executive.cli.interrupts import INTERRUPTS, Interrupts
from executive.errors import ChargehandError
from executive.exitcodes import ExitCode
from executive.fault_load import load_with_faults
from executive.faults import FaultRun, ResolvedFault, apply_faults
from executive.load import CheckedMission
from executive.observers.base import RunResult
from executive.observers.console import ConsoleObserver
from executive.registry import load_backends, load_skills
from executive.runner import MAX_RATE_HZ, Runner

log = logging.getLogger("chargehand")


def chargehand_version() -> str:
    try:
        return version("chargehand")
    except PackageNotFoundError:
        return "unknown"


def default_rrd_path(mission: str, directory: str = "runs") -> Path:
    """``runs/<mission>-<YYYYmmdd-HHMMSS>.rrd`` (a suffix is added if it exists)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = Path(directory) / f"{mission}-{stamp}.rrd"
    n = 1
    while path.exists():
        path = Path(directory) / f"{mission}-{stamp}-{n}.rrd"
        n += 1
    return path


class RunCommand:
    name = "run"
    help = "run a mission (checks it first; nothing moves if a check fails)"
    description = (
        "Check a mission file, start its backend and run it, recording everything to Rerun.\n"
        "Ctrl-C preempts through the mission's recovery path; a second Ctrl-C stops hard.\n\n"
        "examples:\n"
        "  chargehand run missions/ev_charging.yaml                # simulation, recording in runs/\n"
        "  chargehand run missions/ev_charging.yaml --seed 7 --rrd out.rrd\n"
        "  chargehand run missions/ev_charging.yaml --set limits.max_force_n=120\n"
        "  chargehand run missions/ev_charging.yaml --backend ur --host 192.168.1.10\n"
        "  chargehand run missions/mock_demo.yaml --backend mock --no-rrd\n"
        "  chargehand run missions/mock_demo.yaml --rrd runs/mock_demo.rrd\n"
        "  chargehand inspect runs/mock_demo.rrd                   # summarise that recording\n\n"
        "exit codes: 0 succeeded, 1 failed, 2 invalid input, 3 preempted, 4 hardware fault")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("mission", metavar="MISSION.yaml")
        add_override_args(parser)
        add_fault_args(parser)
        parser.add_argument("--host", help="robot controller address (sets robot.settings.ur.host)")
        parser.add_argument("--seed", type=int, default=0, help="randomisation seed of the simulation (default 0)")
        out = parser.add_mutually_exclusive_group()
        out.add_argument("--rrd", metavar="PATH", help="write the recording here (default runs/<mission>-<time>.rrd)")
        out.add_argument("--no-rrd", action="store_true", help="write no recording file")
        parser.add_argument("--connect", metavar="URL", help="stream to a running viewer, e.g. "
                            "rerun+http://127.0.0.1:9876/proxy")
        parser.add_argument("--spawn", action="store_true", help="start a Rerun viewer (needs a display)")
        parser.add_argument("--rate-hz", type=float, help=f"control rate, 1-{MAX_RATE_HZ:g} Hz "
                            "(default: the mission's robot.rate_hz)")
        parser.add_argument("--realtime", action="store_true", help="pace a simulation on the wall clock, as a "
                            "real robot is (deadline misses are then counted)")
        parser.add_argument("--rt-priority", type=int, default=0, metavar="N", help="on a paced run, schedule "
                            "the control loop SCHED_FIFO at priority N (1-99, needs CAP_SYS_NICE; default 0: normal)")
        parser.add_argument("--time-budget-s", type=float, metavar="S", help="end the run through its recovery "
                            "path after S seconds of run time (default: the root's timeout_s, else 3600)")
        parser.add_argument("--quiet", action="store_true", help="print only warnings and the summary")

    def run(self, args: argparse.Namespace) -> int:
        # the recorder's process imports Rerun (0.5-1 s) while this one checks the mission and
        # starts the backend; it is told what to open once the mission is known
        from executive.cli import early as early_child

        early = None
        if not args.no_rrd or args.connect or args.spawn:
            from executive.observers.recorder_process import RecorderProcess

            early = RecorderProcess.start(early_child.take())  # started by the console script
        early_child.discard()  # one started for a run that does not record
        try:
            return self._run_recorded(args, early)
        finally:
            if early is not None:
                early.close()  # idempotent: a no-op after the run closed it

    def _run_recorded(self, args: argparse.Namespace, early: Any) -> int:
        interrupts = INTERRUPTS
        if args.rate_hz is not None and not 1 <= args.rate_hz <= MAX_RATE_HZ:
            raise ChargehandError(f"--rate-hz: expected 1 to {MAX_RATE_HZ:g} Hz, found {args.rate_hz:g}")
        if args.time_budget_s is not None and not 0 < args.time_budget_s <= 86400 * 7:
            raise ChargehandError(f"--time-budget-s: expected 0 to {86400 * 7} s, found {args.time_budget_s:g}")
        if not 0 <= args.rt_priority <= 99:
            raise ChargehandError(f"--rt-priority: expected 0 (normal scheduling) to 99, found {args.rt_priority}")
        if not 0 <= args.seed < 2**32:
            raise ChargehandError(f"--seed: expected 0 to {2**32 - 1}, found {args.seed}")
        overrides = overrides_of(args)
        if args.rate_hz is not None:  # checked like the file, with the backend's own rules
            overrides.append((f"--rate-hz {args.rate_hz:g}", f"robot.rate_hz={args.rate_hz}"))
        if args.host:
            overrides.append((f"--host {args.host}", f"robot.settings.ur.host={args.host}"))
        backends = load_backends()
        mission, faults = load_with_faults(args.mission, overrides, args.faults, load_skills(), backends)
        interrupts.check("while the mission was checked")
        name = mission.spec.robot.backend
        rrd = None if args.no_rrd else Path(args.rrd) if args.rrd else default_rrd_path(mission.name)
        recorder = self._recorder(early, rrd, args.connect, args.spawn)  # before anything can move
        try:
            code = self._run_with(mission, backends.get(name)(), name, recorder, args, interrupts, faults)
        finally:
            if recorder is not None:
                recorder.close()
        error = getattr(recorder, "error", None)
        if error:
            print(f"chargehand: the recording is not complete: {error}", file=sys.stderr)
            if code == ExitCode.SUCCEEDED:
                code = ExitCode.FAILED
        if rrd is not None and rrd.exists() and not error:
            print(f"recording: {rrd}  (open with: rerun {rrd}; headless: rerun --serve-web {rrd}; "
                  f"summary: chargehand inspect {rrd})")
        return code

    @staticmethod
    def _run_with(mission: CheckedMission, factory: Any, name: str, recorder: Any, args: argparse.Namespace,
                  interrupts: Interrupts, faults: list[ResolvedFault]) -> int:
        """Start the backend, run the mission on it, close the backend; the exit code."""
        observers: list[Any] = [ConsoleObserver(quiet=args.quiet)]
        try:
            backend = factory.create(mission.backend_settings, mission.spec.limits, args.seed)
        except Exception as exc:  # the backend's own error types are not ours to import
            print(f"chargehand: backend '{name}' failed to start: {type(exc).__name__}: {exc}", file=sys.stderr)
            return ExitCode.HARDWARE_FAULT
        try:
            if recorder is not None:
                try:  # the recorder process opened its sinks (it started while the backend did)
                    recorder.wait_ready()
                except RuntimeError as exc:
                    raise ChargehandError(f"cannot open the recording ({recorder.rrd_path or args.connect}): "
                                          f"{exc}") from None
                observers.append(recorder)
            apply_faults(faults, FaultRun(backend, name, mission, args.seed))
            runner = Runner(mission, backend, seed=args.seed, observers=observers, backend_name=name,
                            info={"version": chargehand_version()},
                            paced=True if args.realtime else None,
                            time_budget_s=args.time_budget_s, rt_priority=args.rt_priority)
            result: RunResult
            if interrupts.interrupted:
                result = runner.abandon("interrupted while the backend started; nothing moved")
            else:
                interrupts.attach(runner)
                try:
                    result = runner.run()
                finally:
                    interrupts.attach(None)
        finally:
            try:
                backend.close()
            except Exception as exc:
                log.error("backend '%s' failed to close: %s: %s", name, type(exc).__name__, exc)
        return result.exit_code

    @staticmethod
    def _recorder(early: Any, rrd: Path | None, connect: str | None, spawn: bool) -> Any:
        """The Rerun recorder (``early``, told what to open), or None; bad paths and URLs are
        invalid input (exit 2)."""
        if early is None or (rrd is None and not connect and not spawn):
            return None
        if rrd is not None:
            if rrd.is_dir():
                raise ChargehandError(f"--rrd {rrd}: expected a file path, found a directory")
            if rrd.suffix != ".rrd":
                raise ChargehandError(f"--rrd {rrd}: expected a file name ending in .rrd")
        if connect and not connect.startswith(("rerun://", "rerun+http://", "rerun+https://")):
            raise ChargehandError(f"--connect {connect}: expected a Rerun gRPC URL such as "
                                  "rerun+http://127.0.0.1:9876/proxy")
        early.open(rrd, connect_url=connect, spawn=spawn)  # ready-checked once the backend has started
        return early
