"""One run's statechart instance: events in, transitions out to the observers.

:class:`ChartSession` owns the ``StateChart`` object of a run. The runner sends it events with
their cause (outcome and reason); the session hands every transition the chart took to the
observer bus, answers which leaf states are active, whether ``preempt`` is routed from where
the chart is, whether the mission can still succeed, and which outcome the root reached.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from statemachine import StateChart

from executive.bus import ObserverBus
from executive.chart_hooks import ChartHooks
from executive.checks import succeeding_leaves
from executive.compile import PREEMPT_EVENT, CompiledMission, compile_mission
from executive.load import CheckedMission
from executive.observers.base import TransitionInfo
from executive.tree import StateNode


class _Listener:
    """Collects the transitions of one macrostep."""

    def __init__(self) -> None:
        self.taken: list[tuple[str, str, str]] = []

    def after_transition(self, event: Any, source: Any, target: Any) -> None:
        self.taken.append((str(event), source.id, target.id if target is not None else source.id))


class ChartSession:
    """The chart of one run.

    Args:
        mission: the checked mission; hooks: the run's chart hooks (bound here to the
        compiled chart); bus: where transitions go; clock_now: ``(tick, time_s)`` now.
    """

    def __init__(self, mission: CheckedMission, hooks: ChartHooks, bus: ObserverBus,
                 clock_now: Callable[[], tuple[int, float]]) -> None:
        self.compiled: CompiledMission = compile_mission(mission, hooks)
        hooks.compiled = self.compiled
        self.hooks, self.bus, self._clock_now = hooks, bus, clock_now
        self._order = {chart_id: i for i, chart_id in enumerate(self.compiled.order)}
        self._leaf_ids = self.compiled.leaf_ids()
        self._succeeding = succeeding_leaves(mission.root, mission.routes)
        self._listener = _Listener()
        self.sm: StateChart | None = None
        self.cause = ("", "")
        self.current_state = ""
        """The first active leaf state's label (for log lines)."""

    def start(self) -> None:
        """Instantiate the chart: the initial states are entered (their skills start)."""
        self.sm = self.compiled.chart_cls(listeners=[self._listener])
        active = self.active_states()
        self._listener.taken.insert(0, ("__initial__", "", active[0] if active else ""))
        self._flush()

    def send(self, event: str, cause: tuple[str, str], **kwargs: Any) -> None:
        """Send ``event`` (``cause``: the outcome and reason behind it) and report the
        transitions it caused."""
        assert self.sm is not None
        self.hooks.event, self.hooks.reason = event, cause[1]
        self.cause = cause
        self.sm.send(event, **kwargs)
        self._flush()

    def _flush(self) -> None:
        if not self._listener.taken:
            return
        taken, self._listener.taken = self._listener.taken, []
        active = self.active_states()
        outcome, reason = self.cause
        tick, t = self._clock_now()
        label = self.compiled.label
        for ev, src, tgt in taken:
            self.bus.transition(TransitionInfo(label(src), label(tgt), ev, self.hooks.transition_outcome(ev, outcome),
                                               reason, t, tick, active))
        self.current_state = active[0] if active else ""

    def active_states(self) -> tuple[str, ...]:
        """Readable paths of the active leaf states (document order)."""
        if self.sm is None:
            return ()
        leaves = sorted((i for i in self.sm.configuration_values if i in self._leaf_ids), key=self._order.__getitem__)
        return tuple(self.compiled.label(i) for i in leaves)

    def can_preempt(self) -> bool:
        """True when the chart routes ``preempt`` from its current configuration."""
        assert self.sm is not None
        return PREEMPT_EVENT in {e.id for e in self.sm.allowed_events}

    def can_succeed(self) -> bool:
        """True when the mission can still end ``succeeded`` from the active leaf states."""
        assert self.sm is not None
        states = self.compiled.states
        active: list[StateNode] = [states[i].node for i in self.sm.configuration_values
                                   if i in self._leaf_ids and states[i].kind != "final"]
        return any(leaf in self._succeeding for node in active for leaf in node.leaves())

    def root_outcome(self) -> str | None:
        """The root outcome reached, or None while the mission runs."""
        assert self.sm is not None
        if not self.sm.is_terminated:
            return None
        final = next((s.id for s in self.sm.configuration if s.final), "")
        state = self.compiled.states.get(final)
        return state.outcome if state is not None else final
