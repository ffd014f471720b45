"""Compile a checked mission into a python-statemachine 3.x ``StateChart`` class.

The library owns the transition semantics (SCXML): sequences become compound states, parallel
states become ``State.Parallel`` with one compound per region, outcomes become final states,
and a composite state's outcome is signalled by the library's ``done.state.<id>`` event. The
runner signals a skill's outcome, a timeout or the end of a retry wait with events this module
names, and preemption with ``preempt``. An exception raised while entering a skill state
arrives as ``error.execution`` and follows that state's ``failed`` route.

Chart ids are opaque (``s3``, ``w3``, ``r4``, ``f7``): nothing outside this module builds or
parses them. :class:`CompiledMission` carries the maps both ways (node -> id and event, id ->
what it stands for), so state names may contain any character the loader accepts.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from statemachine import State, StateChart
from statemachine.exceptions import InvalidDefinition
from statemachine.state import NestedStateFactory

from executive.errors import ChargehandError
from executive.load import CheckedMission
from executive.skill import FAILED
from executive.tree import ParallelNode, SequenceNode, SkillNode, StateNode

PREEMPT_EVENT = "preempt"
START_ERROR_EVENT = "error.execution"


class StateStartError(ChargehandError):
    """Raised into the chart (as ``error.execution``) when a skill's ``start()`` failed, so
    the error is routed to that state only."""

    def __init__(self, chart_id: str, cause: BaseException) -> None:
        super().__init__(f"{type(cause).__name__}: {cause}")
        self.chart_id = chart_id
        self.cause = cause


class Hooks(Protocol):
    """What the compiled chart calls back into (the runner's private adapter)."""

    def entered(self, chart_id: str) -> None:
        """A state, region or retry wait was entered."""

    def exited(self, chart_id: str) -> None:
        """A state, region or retry wait was exited."""

    def can_retry(self, chart_id: str) -> bool:
        """True when the state ``chart_id`` has attempts left."""

    def final_entered(self, chart_id: str) -> None:
        """An outcome (final state) was entered."""


ChartKind = Literal["state", "wait", "region", "final"]


@dataclass(frozen=True)
class ChartState:
    """What one chart id stands for.

    Attributes:
        kind: a mission ``state``, the retry ``wait`` of a state, the ``region`` wrapper of a
            parallel state's child, or a ``final`` (an outcome of a scope).
        node: the state (for a wait: the state it retries; for a region: the region's state;
            for a final: the scope whose outcome it is, the root included).
        outcome: the outcome of a final, else ``""``.
        label: how people read it (``open_cover/touch``, ``open_cover/touch (retry wait)``,
            ``insert/plug_in/done``, ``succeeded``).
        scope_id: for a final, the chart id of the compound it completes (a sequence or a
            region wrapper; ``""`` for the root's outcomes).
    """

    kind: ChartKind
    node: StateNode
    outcome: str
    label: str
    scope_id: str = ""


@dataclass(frozen=True)
class EventInfo:
    """What an event the runner sends means: ``node`` ended with ``outcome`` (a retry wait's
    end has outcome ``"retry"``)."""

    node: StateNode
    outcome: str


@dataclass
class CompiledMission:
    """The chart class and the maps the runner needs (no string decoding anywhere).

    Attributes:
        chart_cls: the StateChart subclass (instantiate once per run).
        states: chart id -> what it stands for.
        ids: state -> its chart id; wait_ids: retried state -> its wait's chart id.
        outcome_events: (state, outcome) -> the event the runner sends when it ends so.
        wait_done_events: retried state -> the event that ends its retry wait.
        events: every event above -> what it means.
        done_scopes: ``done.state.<id>`` event -> the chart id of the compound it completes
            (the ``scope_id`` of that compound's finals).
        order: chart ids in file order (for listing active states).
    """

    chart_cls: type[StateChart]
    states: dict[str, ChartState] = field(default_factory=dict)
    ids: dict[StateNode, str] = field(default_factory=dict)
    wait_ids: dict[StateNode, str] = field(default_factory=dict)
    outcome_events: dict[tuple[StateNode, str], str] = field(default_factory=dict)
    wait_done_events: dict[StateNode, str] = field(default_factory=dict)
    events: dict[str, EventInfo] = field(default_factory=dict)
    done_scopes: dict[str, str] = field(default_factory=dict)
    order: list[str] = field(default_factory=list)

    def label(self, chart_id: str) -> str:
        """The readable label of a chart id (the id itself if unknown)."""
        state = self.states.get(chart_id)
        return state.label if state is not None else chart_id

    def leaf_ids(self) -> frozenset[str]:
        """Ids that can be leaves of the configuration: skill states, retry waits, outcomes."""
        return frozenset(i for i, s in self.states.items()
                         if (s.kind == "state" and isinstance(s.node, SkillNode)) or s.kind in ("wait", "final"))

    def lane_labels(self) -> list[str]:
        """Labels of every state a run's state lane can show: skill states, retry waits and
        the mission's outcomes, in file order."""
        return [self.states[i].label for i in self.order
                if (self.states[i].kind == "state" and isinstance(self.states[i].node, SkillNode))
                or self.states[i].kind == "wait"
                or (self.states[i].kind == "final" and self.states[i].node.parent is None)]


class _Compiler:
    def __init__(self, mission: CheckedMission, hooks: Hooks) -> None:
        self.mission = mission
        self.routes = mission.routes
        self.hooks = hooks
        self.out = CompiledMission(chart_cls=StateChart)
        self.chart: dict[str, Any] = {}  # chart id -> State (for transitions)
        # (owner, outcome, in a region wrapper) -> final id; a sequence that is a region has
        # finals of its own (its outcomes) and finals in its wrapper (the parallel's outcomes)
        self.finals: dict[tuple[StateNode, str, bool], str] = {}
        self.region_ids: dict[StateNode, str] = {}
        self._n = 0

    def _new_id(self, prefix: str, kind: ChartKind, node: StateNode, label: str, outcome: str = "",
                scope_id: str = "") -> str:
        self._n += 1
        chart_id = f"{prefix}{self._n}"
        self.out.states[chart_id] = ChartState(kind, node, outcome, label, scope_id)
        return chart_id

    def _event(self, node: StateNode, outcome: str, chart_id: str) -> str:
        event = f"{chart_id}.{outcome}"
        self.out.outcome_events[(node, outcome)] = event
        self.out.events[event] = EventInfo(node, outcome)
        return event

    # -- callbacks -------------------------------------------------------------------------
    def _callbacks(self, chart_id: str) -> tuple[Callable[..., None], Callable[..., None]]:
        """The enter and exit callbacks of the chart state ``chart_id``."""
        hooks = self.hooks

        def enter(*_: Any, **__: Any) -> None:
            hooks.entered(chart_id)

        def exit_(*_: Any, **__: Any) -> None:
            hooks.exited(chart_id)

        return enter, exit_

    @staticmethod
    def _active(chart_id: str) -> Callable[..., bool]:
        return lambda *_, machine, **__: chart_id in machine.configuration_values

    def _retry_ok(self, chart_id: str, final_id: str | None) -> Callable[..., bool]:
        hooks = self.hooks
        if final_id is None:
            return lambda *_, **__: hooks.can_retry(chart_id)
        return lambda *_, machine, **__: final_id in machine.configuration_values and hooks.can_retry(chart_id)

    @staticmethod
    def _error_is(chart_id: str) -> Callable[..., bool]:
        return lambda *_, error=None, **__: getattr(error, "chart_id", None) == chart_id

    # -- states ----------------------------------------------------------------------------
    def node(self, node: StateNode) -> Any:
        """The chart state for ``node`` (built recursively)."""
        chart_id = self._new_id("s", "state", node, node.path_str)
        self.out.ids[node] = chart_id
        if isinstance(node, SkillNode):
            for outcome in node.declared_outcomes():
                self._event(node, outcome, chart_id)
            enter, exit_ = self._callbacks(chart_id)
            state = State(node.path_str, enter=enter, exit=exit_)
        elif isinstance(node, SequenceNode):
            attrs = self.scope_attrs(node, list(node.children.values()), region=None)
            enter, exit_ = self._callbacks(chart_id)
            state = NestedStateFactory(chart_id, (State.Compound,), attrs, name=node.path_str, enter=enter, exit=exit_)
            self.out.done_scopes[f"done.state.{chart_id}"] = chart_id
        else:
            assert isinstance(node, ParallelNode)
            attrs = {}
            for region in node.children.values():
                region_id, region_state = self.region(node, region)
                attrs[region_id] = region_state
            enter, exit_ = self._callbacks(chart_id)
            state = NestedStateFactory(chart_id, (State.Parallel,), attrs, name=node.path_str, enter=enter, exit=exit_)
        if node.spec.timeout_s is not None:
            self._event(node, "timeout", chart_id)
        self.chart[chart_id] = state
        return state

    def scope_attrs(self, scope: StateNode, kids: list[StateNode], region: StateNode | None) -> dict[str, Any]:
        """Children (each followed by its retry wait) and the outcome finals of a scope (a
        sequence, or a region of the parallel state ``scope``)."""
        attrs: dict[str, Any] = {}
        first = kids[0] if region is not None or not isinstance(scope, SequenceNode) else scope.initial_child()
        for child in sorted(kids, key=lambda c: c is not first):
            state = self.node(child)
            attrs[self.out.ids[child]] = state
            if child.spec.retry is not None:
                wait_id = self._new_id("w", "wait", child, f"{child.path_str} (retry wait)")
                self.out.wait_ids[child] = wait_id
                event = f"{wait_id}.done"
                self.out.wait_done_events[child] = event
                self.out.events[event] = EventInfo(child, "retry")
                enter, exit_ = self._callbacks(wait_id)
                attrs[wait_id] = self.chart[wait_id] = State(f"{child.path_str} (retry wait)", enter=enter, exit=exit_)
        outcomes = list(scope.own_outcomes())
        owner = region if region is not None else scope
        if region is not None:  # a region gets finals only for the outcomes it can reach
            reached = {r.to for r in self.routes[region].values() if r.kind == "parent"}
            outcomes = [o for o in outcomes if o in reached]
            scope_id = self.region_ids[region]
        else:
            scope_id = self.out.ids.get(scope, "")
        for outcome in outcomes:
            label = f"{owner.path_str}/{outcome}" if owner.path else outcome
            final_id = self._new_id("f", "final", owner, label, outcome, scope_id)
            self.finals[(owner, outcome, region is not None)] = final_id
            attrs[final_id] = self.chart[final_id] = self._final(final_id, outcome)
        return attrs

    def _final(self, final_id: str, label: str) -> Any:
        hooks = self.hooks

        def enter(*_: Any, **__: Any) -> None:
            hooks.final_entered(final_id)

        return State(label, final=True, enter=enter)

    def region(self, parallel: ParallelNode, node: StateNode) -> tuple[str, Any]:
        """A compound wrapping one region: the region's state, its retry wait, and finals for
        the parallel state's outcomes it can reach."""
        region_id = self._new_id("r", "region", node, f"{node.path_str} (region)")
        self.region_ids[node] = region_id
        attrs = self.scope_attrs(parallel, [node], region=node)
        state = NestedStateFactory(region_id, (State.Compound,), attrs, name=f"{node.path_str} (region)")
        self.chart[region_id] = state
        self.out.done_scopes[f"done.state.{region_id}"] = region_id
        return region_id, state

    # -- transitions -----------------------------------------------------------------------
    def target(self, node: StateNode, outcome: str) -> Any:
        route = self.routes[node][outcome]
        parent = node.parent
        assert parent is not None
        if route.kind == "sibling":
            return self.chart[self.out.ids[parent.children[route.to]]]
        if isinstance(parent, ParallelNode):
            return self.chart[self.finals[(node, route.to, True)]]
        return self.chart[self.finals[(parent, route.to, False)]]

    def _to(self, src: Any, node: StateNode, outcome: str, target: Any, events: Iterable[str],
            final_id: str | None = None, extra: Callable[..., bool] | None = None) -> None:
        """Transitions for ``node`` ending with ``outcome`` on each event: to the retry wait
        first when the outcome is retried and attempts are left, else to ``target``."""
        chart_id = self.out.ids[node]
        conds = [c for c in (extra, self._active(final_id) if final_id else None) if c is not None]
        for event in events:
            if outcome in node.retry_outcomes():
                retry = [c for c in (extra, self._retry_ok(chart_id, final_id)) if c is not None]
                src.to(self.chart[self.out.wait_ids[node]], event=event, cond=retry)
            src.to(target, event=event, **({"cond": conds} if conds else {}))

    def wire(self, node: StateNode) -> None:
        chart_id = self.out.ids[node]
        src = self.chart[chart_id]
        routes = self.routes[node]
        for outcome in node.declared_outcomes():
            if outcome not in routes:
                continue
            target = self.target(node, outcome)
            if outcome == "timeout" or isinstance(node, SkillNode):
                self._to(src, node, outcome, target, [self.out.outcome_events[(node, outcome)]])
            else:
                self._to(src, node, outcome, target, [f"done.state.{chart_id}"], self.finals[(node, outcome, False)])
            if isinstance(node, SkillNode) and outcome == FAILED:
                self._to(src, node, outcome, target, [START_ERROR_EVENT], extra=self._error_is(chart_id))
        self._preempt_and_wait(node, src)

    def _preempt_and_wait(self, node: StateNode, src: Any) -> None:
        """The preempt route of ``node`` (also taken from its retry wait) and the wait's
        way back into ``node``."""
        wait_id = self.out.wait_ids.get(node)
        if "preempted" in self.routes[node]:
            target = self.target(node, "preempted")
            src.to(target, event=PREEMPT_EVENT)
            if wait_id is not None:
                self.chart[wait_id].to(target, event=PREEMPT_EVENT)
        if wait_id is not None:
            self.chart[wait_id].to(src, event=self.out.wait_done_events[node])

    def wire_parallel(self, node: ParallelNode) -> None:
        """Completion rules of a parallel state (``done_when``, ``interrupt_on``)."""
        chart_id = self.out.ids[node]
        src = self.chart[chart_id]
        routes = self.routes[node]
        outcomes = list(node.spec.outcomes)
        early = node.early_outcomes()
        for outcome in outcomes:
            if outcome not in routes:
                continue
            target = self.target(node, outcome)
            for region in node.children.values():
                final_id = self.finals.get((region, outcome, True))
                if outcome in early and final_id is not None:
                    self._to(src, node, outcome, target, [f"done.state.{self.region_ids[region]}"], final_id)
            if node.spec.done_when == "all":
                self._to(src, node, outcome, target, [f"done.state.{chart_id}"],
                         extra=self._all_done_is(node, outcome, outcomes))
        if "timeout" in routes:
            self._to(src, node, "timeout", self.target(node, "timeout"),
                     [self.out.outcome_events[(node, "timeout")]])
        self._preempt_and_wait(node, src)

    def _all_done_is(self, node: ParallelNode, outcome: str, order: list[str]) -> Callable[..., bool]:
        """True when, all regions being final, ``outcome`` is the first in ``order`` reached."""
        finals = [(o, self.finals[(r, o, True)]) for r in node.children.values() for o in order
                  if (r, o, True) in self.finals]

        def cond(*_: Any, machine: Any, **__: Any) -> bool:
            active = machine.configuration_values
            reached = {o for o, final_id in finals if final_id in active}
            return next((o for o in order if o in reached), None) == outcome

        return cond

    def build(self) -> CompiledMission:
        root = self.mission.root
        attrs = self.scope_attrs(root, list(root.children.values()), region=None)
        for node in root.walk():
            if node is root:
                continue
            if isinstance(node, ParallelNode):
                self.wire_parallel(node)
            else:
                self.wire(node)
        if (root, FAILED, False) in self.finals:
            # Safety net: an error nobody claims (a bug, not a skill) ends the mission as failed.
            failed = self.chart[self.finals[(root, FAILED, False)]]
            for child in root.children.values():
                self.chart[self.out.ids[child]].to(failed, event=START_ERROR_EVENT)
        self.out.order = _document_order(self, root)
        clash = [k for k in attrs if hasattr(StateChart, k)]
        if clash:
            raise ChargehandError(f"internal: chart ids clash with StateChart attributes: {clash}")
        attrs["__module__"] = __name__
        try:
            self.out.chart_cls = type(f"Mission_{root.name}", (StateChart,), attrs)
        except InvalidDefinition as exc:
            raise ChargehandError(f"{self.mission.file}: the statechart library refused the "
                                  f"compiled mission: {exc}") from exc
        return self.out

def _document_order(compiler: _Compiler, root: StateNode) -> list[str]:
    """Chart ids in file order: each state, then its retry wait, then its scope's finals."""
    order: list[str] = []

    def finals_of(owner: StateNode, region: bool) -> list[str]:
        return [f for (o, _, r), f in compiler.finals.items() if o is owner and r is region]

    def visit(kids: Iterable[StateNode], owner: StateNode, region: bool) -> None:
        for child in kids:
            order.append(compiler.out.ids[child])
            if isinstance(child, ParallelNode):
                for reg in child.children.values():
                    order.append(compiler.region_ids[reg])
                    visit([reg], reg, True)
            elif isinstance(child, SequenceNode):
                visit(child.children.values(), child, False)
            if child in compiler.out.wait_ids:
                order.append(compiler.out.wait_ids[child])
        order.extend(finals_of(owner, region))

    visit(root.children.values(), root, False)
    return order


def compile_mission(mission: CheckedMission, hooks: Hooks) -> CompiledMission:
    """Build the chart class for ``mission`` with callbacks into ``hooks``. Costs a few ms."""
    return _Compiler(mission, hooks).build()
