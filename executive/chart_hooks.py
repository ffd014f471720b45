"""What the compiled statechart calls back into: the runner's private adapter.

The chart (the library) decides what is entered and exited; :class:`ChartHooks` turns each
entry and exit into bookkeeping: timers and attempts (:mod:`executive.timers`), skill starts
and stops (:mod:`executive.activity`), visits, and the outcome each composite reached. It
implements :class:`executive.compile.Hooks` and is not part of the public API.
"""

from __future__ import annotations

from collections.abc import Callable

from executive.activity import ActiveSkills, Visits
from executive.compile import PREEMPT_EVENT, START_ERROR_EVENT, CompiledMission
from executive.skill import FAILED
from executive.timers import Timers
from executive.tree import SkillNode, StateNode


class ChartHooks:
    """Callbacks of one run's chart.

    Args:
        timers, skills, visits: the run's bookkeeping.
        now_s: the run clock.
        stop_failed(node, exc): called when a skill's ``stop`` raised (the runner stops the
            robot for it).

    Attributes:
        event: the event the runner is sending (set before each send).
        reason: why (a skill's reason, a timeout, a preemption).
        last_final: compound chart id -> the outcome its final state reached.
    """

    compiled: CompiledMission
    """Set right after compiling (the chart is compiled with these hooks, then bound to them)."""

    def __init__(self, timers: Timers, skills: ActiveSkills, visits: Visits,
                 now_s: Callable[[], float], stop_failed: Callable[[StateNode, Exception], None]) -> None:
        self.timers, self.skills, self.visits = timers, skills, visits
        self.now_s = now_s
        self.stop_failed = stop_failed
        self.event = ""
        self.reason = ""
        self.last_final: dict[str, str] = {}

    def entered(self, chart_id: str) -> None:
        state = self.compiled.states[chart_id]
        now = self.now_s()
        if state.kind == "wait":
            self.timers.wait_entered(state.node, now)
            self.visits.open(chart_id, state.label, now)
            return
        if state.kind != "state":
            return
        node = state.node
        info = self.compiled.events.get(self.event)
        from_retry = info is not None and info.node is node and info.outcome == "retry"
        self.timers.entered(node, now, from_retry=from_retry)
        if isinstance(node, SkillNode):
            self.visits.open(chart_id, node.path_str, now)
            error = self.skills.start(node, self.timers.attempt(node))
            if error is not None:
                # routed as error.execution at the next tick, not inside this macrostep
                self.timers.defer_start_error(node, error)

    def exited(self, chart_id: str) -> None:
        state = self.compiled.states[chart_id]
        now = self.now_s()
        if state.kind == "wait":
            self.timers.wait_exited(state.node)
            self.visits.close(chart_id, now, self.exit_outcome(state.node), self.reason)
            return
        if state.kind != "state":
            return
        node = state.node
        self.timers.exited(node)
        self.visits.close(chart_id, now, self.exit_outcome(node), self.reason)
        if isinstance(node, SkillNode):
            error = self.skills.stop(node)
            if error is not None:
                self.stop_failed(node, error)

    def can_retry(self, chart_id: str) -> bool:
        return self.timers.can_retry(self.compiled.states[chart_id].node)

    def final_entered(self, chart_id: str) -> None:
        state = self.compiled.states[chart_id]
        if state.scope_id:
            self.last_final[state.scope_id] = state.outcome

    def exit_outcome(self, node: StateNode) -> str:
        """How ``node`` ends under the current event: its outcome, ``preempted``, ``failed``
        (a start error), or ``stopped`` (something else ended it, e.g. a sibling region)."""
        info = self.compiled.events.get(self.event)
        if info is not None and info.node is node:
            return info.outcome
        if self.event == PREEMPT_EVENT:
            return "preempted"
        if self.event == START_ERROR_EVENT:
            return FAILED
        return "stopped"

    def transition_outcome(self, event: str, cause: str) -> str:
        """The outcome to report for a transition taken on ``event``."""
        scope = self.compiled.done_scopes.get(event)
        if scope is not None:
            return self.last_final.get(scope, "")
        return "" if event == "__initial__" else cause
