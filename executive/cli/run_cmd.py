"""``chargehand run``: check a mission, start its backend, run it, record it.

Nothing moves before the whole mission (and the overrides) passed every check. Ctrl-C (or
SIGTERM) sends ``preempt``: the mission's recovery path runs (e.g. retract). A second Ctrl-C
stops hard (robot stopped at once). The recording is closed properly in every case.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import Any

from executive.cli.commands import add_override_args, overrides_of
from executive.errors import ChargehandError
from executive.load import load_mission
from executive.observers.console import ConsoleObserver
from executive.registry import load_backends, load_skills
from executive.runner import MAX_RATE_HZ, Runner

EXIT_FAULT = 4


def default_rrd_path(mission: str, directory: str = "runs") -> Path:
    """``runs/<mission>-<YYYYmmdd-HHMMSS>.rrd`` (a suffix is added if it exists)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = Path(directory) / f"{mission}-{stamp}.rrd"
    n = 1
    while path.exists():
        path = Path(directory) / f"{mission}-{stamp}-{n}.rrd"
        n += 1
    return path


@contextlib.contextmanager
def preemption_signals(runner: Runner) -> Iterator[None]:
    """SIGINT/SIGTERM: first preempts through the mission, second stops hard."""
    count = {"n": 0}

    def handler(signum: int, frame: FrameType | None) -> None:
        count["n"] += 1
        if count["n"] == 1:
            print("\nchargehand: preempting (recovery path); Ctrl-C again to stop hard", file=sys.stderr)
            runner.preempt()
        else:
            print("\nchargehand: hard stop", file=sys.stderr)
            runner.hard_stop()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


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
        "  chargehand run missions/smoke.yaml --backend mock --no-rrd\n\n"
        "exit codes: 0 succeeded, 1 failed, 2 invalid input, 3 preempted, 4 hardware fault")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("mission", metavar="MISSION.yaml")
        add_override_args(parser)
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
        parser.add_argument("--quiet", action="store_true", help="print only warnings and the summary")

    def run(self, args: argparse.Namespace) -> int:
        if args.rate_hz is not None and not 1 <= args.rate_hz <= MAX_RATE_HZ:
            raise ChargehandError(f"--rate-hz: expected 1 to {MAX_RATE_HZ:g} Hz, found {args.rate_hz:g}")
        overrides = overrides_of(args)
        if args.rate_hz is not None:  # checked like the file, with the backend's own rules
            overrides.append((f"--rate-hz {args.rate_hz:g}", f"robot.rate_hz={args.rate_hz}"))
        if args.host:
            overrides.append((f"--host {args.host}", f"robot.settings.ur.host={args.host}"))
        backends = load_backends()
        mission = load_mission(args.mission, load_skills(), backends, overrides)
        name = mission.spec.robot.backend
        rrd = None if args.no_rrd else Path(args.rrd) if args.rrd else default_rrd_path(mission.name)
        recorder = self._recorder(rrd, args.connect, args.spawn)  # before anything can move
        factory = backends.get(name)()
        try:
            backend = factory.create(mission.backend_settings, mission.spec.limits, args.seed)
        except Exception as exc:  # the backend's own error types are not ours to import
            if recorder is not None:
                recorder.close()
            print(f"chargehand: backend '{name}' failed to start: {type(exc).__name__}: {exc}", file=sys.stderr)
            return EXIT_FAULT
        observers: list[Any] = [ConsoleObserver(quiet=args.quiet)]
        if recorder is not None:
            observers.append(recorder)
        try:
            runner = Runner(mission, backend, seed=args.seed, observers=observers, backend_name=name)
            with preemption_signals(runner):
                result = runner.run()
        finally:
            if recorder is not None:
                recorder.close()
            backend.close()
        if rrd is not None:
            print(f"recording: {rrd}  (open with: rerun {rrd}; headless: rerun --serve-web {rrd}; "
                  f"summary: chargehand inspect {rrd})")
        return result.exit_code

    @staticmethod
    def _recorder(rrd: Path | None, connect: str | None, spawn: bool) -> Any:
        """The Rerun recorder, or None; bad paths and URLs are invalid input (exit 2)."""
        if rrd is None and not connect and not spawn:
            return None
        if rrd is not None:
            if rrd.is_dir():
                raise ChargehandError(f"--rrd {rrd}: expected a file path, found a directory")
            if rrd.suffix != ".rrd":
                raise ChargehandError(f"--rrd {rrd}: expected a file name ending in .rrd")
        if connect and not connect.startswith(("rerun://", "rerun+http://", "rerun+https://")):
            raise ChargehandError(f"--connect {connect}: expected a Rerun gRPC URL such as "
                                  "rerun+http://127.0.0.1:9876/proxy")
        from executive.observers.rerun_recorder import RerunRecorder

        try:
            return RerunRecorder(rrd, connect_url=connect, spawn=spawn)
        except (OSError, RuntimeError, ValueError) as exc:
            raise ChargehandError(f"cannot open the recording ({rrd or connect}): {exc}") from exc
