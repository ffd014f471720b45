"""How a run ends: stop requests, the time budget, the failures seen, the robot made safe, and
the result with its exit code.

:class:`Ending` decides, once per tick, whether the run must be preempted (Ctrl-C, SIGTERM, an
exhausted time budget) or stopped hard, and builds the :class:`RunResult`. The exit-code rules
are :func:`executive.exitcodes.run_exit_code`'s: a failure that came before a preemption keeps
the run failed (exit 1, the failing state named) when, at the stop request, the mission could no
longer succeed (it was on its failure path, e.g. in its ``recover`` state); a command the robot refused keeps it failed
whatever the mission's routing; a robot that cannot be made safe is a hardware fault (exit 4).

:class:`RunClosing` does the last things to the robot: a hard stop (``safe_stop`` before and
after stopping every active skill, since a skill's ``stop`` may itself command a motion), and
the backend's ``make_safe`` (unlock a protective stop and release a contact force).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from executive.activity import ActiveSkills
from executive.backend import Backend
from executive.exitcodes import ExitCode, run_exit_code
from executive.observers.base import RunResult, Visit
from executive.tree import SkillNode

GRACE_S = 60.0
"""After the time budget ran out, how long (run time) the recovery path may take before the
run is stopped hard."""
MAKE_SAFE_TIMEOUT_S = 20.0
"""Longest wall time the backend's ``make_safe`` may take at the end of a run."""


class _Clock(Protocol):
    def now_s(self) -> float: ...


@dataclass(frozen=True)
class Action:
    """What the runner must do this tick: send ``preempt`` (the mission's recovery path), or
    end the run hard with ``outcome`` and ``reason``."""

    send_preempt: bool
    outcome: str
    reason: str


@dataclass(frozen=True)
class Safety:
    """How the robot was left: ``safe``, and what was done to make it so (``""``: nothing)."""

    safe: bool
    text: str = ""


class Ending:
    """Stop requests, time budget and failures of one run. ``request_*`` are signal-safe.

    Args:
        clock: the run clock. budget_s: run time after which the run is preempted (failed).
    """

    def __init__(self, clock: _Clock, budget_s: float) -> None:
        self.clock = clock
        self.budget_s = budget_s
        self.preempt_requested = False
        self.hard_requested = False
        self.requested_at_tick: int | None = None
        self._preempt_sent = False
        self._budget_hit_s: float | None = None
        self.last_failure: tuple[str, str, str] | None = None
        self._before_stop: tuple[str, str, str] | None = None
        self._doomed_at_stop = False
        self._stop_seen = False

    @property
    def stop_requested(self) -> bool:
        return self.preempt_requested or self.hard_requested

    def request_preempt(self, tick: int) -> None:
        self.preempt_requested = True
        if self.requested_at_tick is None:
            self.requested_at_tick = tick

    def request_hard_stop(self, tick: int) -> None:
        self.hard_requested = True
        if self.requested_at_tick is None:
            self.requested_at_tick = tick

    def record_failure(self, path: str, outcome: str, reason: str) -> None:
        """A state ended in a failure outcome (kept: the last one, and the last one before any
        stop was requested)."""
        self.last_failure = (path, outcome, reason)
        if not self.stop_requested:
            self._before_stop = self.last_failure

    def action(self, state: str, can_preempt: bool, can_succeed: bool) -> Action | None:
        """What to do at this tick (None: carry on). ``state``: the active leaf state;
        ``can_preempt``: the chart routes ``preempt`` from where it is; ``can_succeed``: the
        mission can still succeed from the active states (if not, a failure came before the
        stop request, and the run stays failed)."""
        if self.stop_requested and self.requested_at_tick is not None and not self._stop_seen:
            self._stop_seen = True
            self._doomed_at_stop = self._before_stop is not None and not can_succeed
        if self.hard_requested:
            return Action(False, "preempted", "hard stop requested")
        if self.preempt_requested and not self._preempt_sent:
            self._preempt_sent = True
            if can_preempt:
                return Action(True, "preempted", "preemption requested")
            return Action(False, "preempted", "preempted; the mission routes no recovery")
        now = self.clock.now_s()
        if self._budget_hit_s is None and now >= self.budget_s:
            self._budget_hit_s = now
            reason = f"the run's time budget of {self.budget_s:g} s ran out in {state or 'the root state'}"
            self.record_failure(state or "(root)", "time_budget", reason)
            if can_preempt and not self._preempt_sent:
                self._preempt_sent = True
                return Action(True, "failed", reason)
            return Action(False, "failed", reason)
        if self._budget_hit_s is not None and now >= self._budget_hit_s + GRACE_S:
            return Action(False, "failed", f"the recovery path did not end within {GRACE_S:g} s after the "
                                           f"time budget of {self.budget_s:g} s ran out")
        return None

    def result(self, outcome: str, reason: str, fault: str | None, safety: Safety,
               refusals: Sequence[tuple[SkillNode, str]], ticks: int, sim_time_s: float, wall_time_s: float,
               visits: list[Visit], summary: dict[str, Any]) -> RunResult:
        """The run's result (exit code by :func:`run_exit_code`)."""
        user_stop = self.stop_requested
        budget = self._budget_hit_s is not None
        preempted = user_stop or (outcome == "preempted" and not budget)
        failed_first = self._doomed_at_stop and user_stop
        code = run_exit_code(outcome, fault=fault is not None, preempted=preempted,
                             failed_first=failed_first or (budget and not user_stop),
                             refused=bool(refusals), unsafe=not safety.safe)
        failed_state, failure = None, ""
        if code in (ExitCode.FAILED, ExitCode.HARDWARE_FAULT):
            failing = self._before_stop if failed_first else self.last_failure
            if failing is None and refusals:
                failing = (refusals[0][0].path_str, "refused", refusals[0][1])
            if failing is not None:
                failed_state, failure = failing[0], f"{failing[1]}: {failing[2]}".rstrip(": ")
        if not safety.safe:
            failure = f"could not make the robot safe: {safety.text}" + (f" (after {failure})" if failure else "")
        if safety.text:
            summary["make_safe"] = safety.text
        return RunResult(outcome, int(code), preempted, fault, failed_state, failure or reason, ticks, sim_time_s,
                         wall_time_s, visits, summary)


class RunClosing:
    """The last commands to the robot at the end of a run."""

    def __init__(self, backend: Backend, skills: ActiveSkills, log: Callable[[str, str, str], None]) -> None:
        self.backend, self.skills, self.log = backend, skills, log

    def stop_everything(self) -> None:
        """Hard stop: brake, stop every active skill, brake again (a skill's ``stop`` may have
        commanded a motion; the robot must end braking whatever the skills did)."""
        self.backend.safe_stop()
        for node, exc in self.skills.stop_all():
            self.log("error", f"{type(exc).__name__} in stop(): {exc}", node.path_str)
        self.backend.safe_stop()

    def make_safe(self) -> Safety:
        """Ask the backend to leave the robot safe (unlock a protective stop, release a contact
        force). Blocks for at most :data:`MAKE_SAFE_TIMEOUT_S`. Backends without
        ``make_safe`` are taken as safe."""
        make_safe = getattr(self.backend, "make_safe", None)
        if make_safe is None:
            return Safety(True)
        try:
            safe, text = make_safe(MAKE_SAFE_TIMEOUT_S)
        except Exception as exc:
            safe, text = False, f"make_safe failed: {type(exc).__name__}: {exc}"
        if text:
            self.log("info" if safe else "error", text, "")
        return Safety(bool(safe), str(text))

    def summary(self) -> dict[str, Any]:
        try:
            return dict(self.backend.summary())
        except Exception as exc:
            return {"summary_error": f"{type(exc).__name__}: {exc}"}
