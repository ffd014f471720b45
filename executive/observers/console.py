"""Console observer: one line per state change and a summary at the end."""

from __future__ import annotations

import sys
from typing import TextIO

from executive.observers.base import Observer, RunInfo, RunResult, TransitionInfo

_LEVELS = {"debug": 0, "info": 1, "warning": 2, "error": 3}


class ConsoleObserver(Observer):
    """Prints progress (state path, simulated time) and a final summary.

    ``quiet`` keeps only warnings, errors and the summary.
    """

    def __init__(self, stream: TextIO | None = None, quiet: bool = False) -> None:
        self.out = stream or sys.stdout
        self.quiet = quiet
        self._last: tuple[str, ...] = ()

    def _print(self, text: str) -> None:
        print(text, file=self.out, flush=True)

    def on_run_start(self, info: RunInfo) -> None:
        if not self.quiet:
            self._print(f"mission '{info.mission}' ({info.file}) on backend '{info.backend}', "
                        f"seed {info.seed}, {info.rate_hz:g} Hz")

    def on_transition(self, transition: TransitionInfo) -> None:
        if self.quiet or transition.active == self._last:
            return
        self._last = transition.active
        why = f" [{transition.outcome}]" if transition.outcome else ""
        reason = f" - {transition.reason}" if transition.reason and transition.outcome else ""
        where = " | ".join(transition.active) or transition.target
        self._print(f"[{transition.time_s:8.3f} s]{why}{reason} -> {where}")

    def on_log(self, level: str, text: str, state: str, tick: int, time_s: float) -> None:
        floor = 2 if self.quiet else 1
        if _LEVELS.get(level, 1) >= floor:
            self._print(f"[{time_s:8.3f} s] {level.upper():7s} {state}: {text}")

    def on_run_end(self, result: RunResult) -> None:
        rtf = result.sim_time_s / result.wall_time_s if result.wall_time_s > 0 else float("inf")
        self._print(f"outcome: {result.outcome} (exit code {result.exit_code}) after "
                    f"{result.sim_time_s:.2f} s run time, {result.wall_time_s:.2f} s wall "
                    f"({rtf:.1f}x real time), {result.ticks} ticks")
        if result.failed_state:
            self._print(f"failing state: {result.failed_state} ({result.failure})")
        elif result.exit_code and result.failure:
            self._print(f"reason: {result.failure}")
        cycle = {k: v for k, v in result.summary.items() if k.startswith(("cycle", "control_", "deadline_"))}
        for key, value in result.summary.items():
            if key not in cycle and key != "observer_drops":
                self._print(f"  {key}: {value}")
        if cycle:
            s = result.summary
            drops = s.get("observer_drops", 0)
            p50, p99 = s.get("control_p50_us", 0), s.get("control_p99_us", 0)
            self._print(f"  control cycle: p50 {p50:.0f} us, p99 {p99:.0f} us, max {s.get('cycle_max_us', 0):.0f} us "
                        f"over {s.get('cycles', 0)} cycles; "
                        f"{s.get('deadline_misses', 0)} deadline misses"
                        + (f"; {drops} observer items dropped" if drops else ""))
            by_part = [f"{k.rsplit('.', 1)[1]} {v}" for k, v in s.items() if k.startswith("deadline_misses_by_part.")]
            if s.get("deadline_misses_late"):
                by_part.append(f"late start {s['deadline_misses_late']}")
            if by_part:
                self._print(f"  deadline misses by part: {', '.join(by_part)}")
            by_state = sorted(((v, k.split('.', 1)[1]) for k, v in s.items()
                               if k.startswith("deadline_misses_by_state.")), reverse=True)
            if by_state:
                self._print("  deadline misses by state: " + ", ".join(f"{k} {v}" for v, k in by_state[:6]))
