"""Compile a checked mission into a python-statemachine 3.x ``StateChart`` class.

The library owns the transition semantics (SCXML): sequences become compound states,
parallel states become ``State.Parallel`` with one compound per region, outcomes become final
states, and a state's outcome is signalled by the event ``done.state.<id>`` (compounds) or by
an event the runner sends (skills: ``<id>.<outcome>``; timeouts: ``<id>.timeout``; retry
waits: ``<id>.done``; preemption: ``preempt``). An exception raised while entering a skill
state arrives as ``error.execution`` and follows that state's ``failed`` route.

Identifiers inside the chart: ``s_<path>`` for states (path joined by ``__``), ``r_<path>`` for
region wrappers, ``w_<path>`` for retry waits, ``f_<scope>___<outcome>`` for outcomes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from statemachine import State, StateChart
from statemachine.exceptions import InvalidDefinition
from statemachine.state import NestedStateFactory

from executive.errors import ChargehandError
from executive.load import CheckedMission
from executive.tree import StateNode

PREEMPT_EVENT = "preempt"


class StateStartError(ChargehandError):
    """Raised from a state's enter callback so ``error.execution`` can be routed to it."""

    def __init__(self, uid: str, cause: BaseException) -> None:
        super().__init__(f"{type(cause).__name__}: {cause}")
        self.uid = uid
        self.cause = cause


class Hooks(Protocol):
    """What the compiled chart calls back into (the runner)."""

    def entered(self, uid: str) -> None:
        """A state (any kind, ``uid`` as in :func:`state_uid`) was entered."""

    def exited(self, uid: str) -> None:
        """A state was exited."""

    def can_retry(self, uid: str) -> bool:
        """True when the state ``uid`` has attempts left."""

    def final_entered(self, chart_id: str) -> None:
        """An outcome (final state) was entered."""


def state_uid(node: StateNode) -> str:
    return "s_" + "__".join(node.path)


def final_uid(scope: StateNode, outcome: str, region: bool = False) -> str:
    prefix = ("r_" if region else "") + "__".join(scope.path)
    return f"f_{prefix}___{outcome}" if prefix else f"f_{outcome}"


def region_uid(node: StateNode) -> str:
    return "r_" + "__".join(node.path)


def wait_uid(node: StateNode) -> str:
    return "w_" + "__".join(node.path)


def outcome_event(uid: str, outcome: str) -> str:
    return f"{uid}.{outcome}"


@dataclass
class CompiledMission:
    """The chart class and the tables the runner needs.

    Attributes:
        chart_cls: the StateChart subclass (instantiate once per run).
        nodes: state uid -> node.
        waits: retry-wait uid -> the node it retries.
        finals: final-state id -> (scope path, outcome); root finals have scope ``""``.
        labels: chart id -> readable path (``open_cover/touch``, ``open_cover/touch (retry wait)``).
    """

    chart_cls: type[StateChart]
    nodes: dict[str, StateNode] = field(default_factory=dict)
    waits: dict[str, StateNode] = field(default_factory=dict)
    finals: dict[str, tuple[str, str]] = field(default_factory=dict)
    labels: dict[str, str] = field(default_factory=dict)
    order: list[str] = field(default_factory=list)


class _Compiler:
    def __init__(self, mission: CheckedMission, hooks: Hooks) -> None:
        self.mission = mission
        self.hooks = hooks
        self.out = CompiledMission(chart_cls=StateChart)
        self.states: dict[str, Any] = {}  # uid -> State (for transitions)

    # -- callbacks -------------------------------------------------------------------------
    def _enter(self, uid: str) -> Callable[..., None]:
        hooks = self.hooks

        def enter(*_: Any, **__: Any) -> None:
            hooks.entered(uid)

        return enter

    def _exit(self, uid: str) -> Callable[..., None]:
        hooks = self.hooks

        def exit_(*_: Any, **__: Any) -> None:
            hooks.exited(uid)

        return exit_

    @staticmethod
    def _final_active(chart_id: str) -> Callable[..., bool]:
        return lambda *_, machine, **__: chart_id in machine.configuration_values

    def _retry_ok(self, uid: str, chart_id: str | None) -> Callable[..., bool]:
        hooks = self.hooks
        if chart_id is None:
            return lambda *_, **__: hooks.can_retry(uid)
        return lambda *_, machine, **__: (chart_id in machine.configuration_values
                                          and hooks.can_retry(uid))

    def _final(self, fid: str, label: str) -> Any:
        hooks = self.hooks

        def enter(*_: Any, **__: Any) -> None:
            hooks.final_entered(fid)

        return State(label, final=True, enter=enter)

    @staticmethod
    def _error_is(uid: str) -> Callable[..., bool]:
        return lambda *_, error=None, **__: getattr(error, "uid", None) == uid

    # -- states ----------------------------------------------------------------------------
    def node(self, node: StateNode) -> Any:
        """The chart state for ``node`` (built recursively)."""
        uid = state_uid(node)
        self.out.nodes[uid] = node
        self.out.labels[uid] = node.path_str
        if node.kind == "skill":
            state = State(node.path_str, enter=self._enter(uid), exit=self._exit(uid))
        elif node.kind == "sequence":
            attrs = self.scope_attrs(node, node.children.values(), region=False)
            state = NestedStateFactory(uid, (State.Compound,), attrs, name=node.path_str,
                                       enter=self._enter(uid), exit=self._exit(uid))
        else:
            attrs = {region_uid(r): self.region(node, r) for r in node.children.values()}
            state = NestedStateFactory(uid, (State.Parallel,), attrs, name=node.path_str,
                                       enter=self._enter(uid), exit=self._exit(uid))
        self.states[uid] = state
        return state

    def scope_attrs(self, scope: StateNode, children: Any, region: bool) -> dict[str, Any]:
        """Children (each followed by its retry wait) and the outcome finals of a scope."""
        attrs: dict[str, Any] = {}
        kids = list(children)
        first = scope.initial_child() if not region else kids[0]
        for child in sorted(kids, key=lambda c: c is not first):
            attrs[state_uid(child)] = self.node(child)
            if child.spec.retry is not None:
                wuid = wait_uid(child)
                self.out.waits[wuid] = child
                self.out.labels[wuid] = f"{child.path_str} (retry wait)"
                attrs[wuid] = self.states[wuid] = State(f"{child.path_str} (retry wait)",
                                                        enter=self._enter(wuid), exit=self._exit(wuid))
        outcomes = list(scope.spec.outcomes)  # type: ignore[attr-defined]
        if region:  # a region gets finals only for the outcomes it can reach
            reached = {r.to for r in kids[0].routes.values() if r.kind == "parent"}
            outcomes = [o for o in outcomes if o in reached]
        for outcome in outcomes:
            fid = final_uid(scope if not region else kids[0], outcome, region)
            attrs[fid] = self.states[fid] = self._final(fid, outcome)
            scope_path = "/".join(kids[0].path) if region else scope.path_str
            self.out.finals[fid] = (scope_path, outcome)
            self.out.labels[fid] = f"{scope_path}/{outcome}" if scope_path else outcome
        return attrs

    def region(self, parallel: StateNode, node: StateNode) -> Any:
        """A compound wrapping one region: the region's state, its retry wait, and finals for
        the parallel state's outcomes."""
        ruid = region_uid(node)
        attrs = self.scope_attrs(parallel, [node], region=True)
        self.out.labels[ruid] = f"{node.path_str} (region)"
        state = NestedStateFactory(ruid, (State.Compound,), attrs, name=f"{node.path_str} (region)")
        self.states[ruid] = state
        return state

    # -- transitions -----------------------------------------------------------------------
    def target(self, node: StateNode, outcome: str) -> Any:
        route = node.routes[outcome]
        parent = node.parent
        assert parent is not None
        if route.kind == "sibling":
            return self.states[state_uid(parent.children[route.to])]
        if parent.kind == "parallel":
            return self.states[final_uid(node, route.to, region=True)]
        return self.states[final_uid(parent, route.to)]

    def wire(self, node: StateNode) -> None:
        uid = state_uid(node)
        src = self.states[uid]
        for outcome in node.declared_outcomes():
            if outcome not in node.routes:
                continue
            tgt = self.target(node, outcome)
            if outcome == "timeout":
                events, cond = [outcome_event(uid, "timeout")], None
            elif node.kind == "skill":
                events, cond = [outcome_event(uid, outcome)], None
            else:
                events, cond = self.compound_events(node, outcome)
            for event in events:
                if outcome in node.retry_outcomes():
                    src.to(self.states[wait_uid(node)], event=event, cond=self._retry_ok(uid, cond))
                kwargs = {"cond": self._final_active(cond)} if cond else {}
                src.to(tgt, event=event, **kwargs)
            if node.kind == "skill" and outcome == "failed":
                if "failed" in node.retry_outcomes():
                    src.to(self.states[wait_uid(node)], event="error.execution",
                           cond=[self._error_is(uid), self._retry_ok(uid, None)])
                src.to(tgt, event="error.execution", cond=self._error_is(uid))
        self._preempt_and_wait(node, src)

    def _preempt_and_wait(self, node: StateNode, src: Any) -> None:
        """The preempt route of ``node`` (also taken from its retry wait) and the wait's
        way back into ``node``."""
        wuid = wait_uid(node) if node.spec.retry is not None else None
        if "preempted" in node.routes:
            target = self.target(node, "preempted")
            src.to(target, event=PREEMPT_EVENT)
            if wuid is not None:
                self.states[wuid].to(target, event=PREEMPT_EVENT)
        if wuid is not None:
            self.states[wuid].to(src, event=outcome_event(wuid, "done"))

    def compound_events(self, node: StateNode, outcome: str) -> tuple[list[str], str | None]:
        """Events (and the final that must be active) meaning ``node`` ended with ``outcome``."""
        uid = state_uid(node)
        if node.kind == "sequence":
            return [f"done.state.{uid}"], final_uid(node, outcome)
        raise AssertionError("parallel outcomes are wired by wire_parallel")

    def wire_parallel(self, node: StateNode) -> None:
        """Completion rules of a parallel state (``done_when``, ``interrupt_on``)."""
        uid = state_uid(node)
        src = self.states[uid]
        spec = node.spec
        outcomes = list(spec.outcomes)  # type: ignore[attr-defined]
        early = outcomes if spec.done_when == "first" else (  # type: ignore[attr-defined]
            spec.interrupt_on if spec.interrupt_on is not None  # type: ignore[attr-defined]
            else [o for o in outcomes if o == "failed"])
        for outcome in outcomes:
            if outcome not in node.routes:
                continue
            tgt = self.target(node, outcome)
            for region in node.children.values():
                fid = final_uid(region, outcome, region=True)
                if outcome in early and fid in self.states:
                    event = f"done.state.{region_uid(region)}"
                    if outcome in node.retry_outcomes():
                        src.to(self.states[wait_uid(node)], event=event, cond=self._retry_ok(uid, fid))
                    src.to(tgt, event=event, cond=self._final_active(fid))
            if spec.done_when == "all":  # type: ignore[attr-defined]
                cond = self._all_done_is(node, outcome, outcomes)
                if outcome in node.retry_outcomes():
                    src.to(self.states[wait_uid(node)], event=f"done.state.{uid}",
                           cond=[cond, self._retry_ok(uid, None)])
                src.to(tgt, event=f"done.state.{uid}", cond=cond)
        if "timeout" in node.routes:
            event = outcome_event(uid, "timeout")
            if "timeout" in node.retry_outcomes():
                src.to(self.states[wait_uid(node)], event=event, cond=self._retry_ok(uid, None))
            src.to(self.target(node, "timeout"), event=event)
        self._preempt_and_wait(node, src)

    def _all_done_is(self, node: StateNode, outcome: str, order: list[str]) -> Callable[..., bool]:
        """True when, all regions being final, ``outcome`` is the first in ``order`` reached."""
        finals = [(o, final_uid(r, o, region=True)) for r in node.children.values() for o in order]

        def cond(*_: Any, machine: Any, **__: Any) -> bool:
            active = machine.configuration_values
            reached = {o for o, fid in finals if fid in active}
            return next((o for o in order if o in reached), None) == outcome

        return cond

    def build(self) -> CompiledMission:
        root = self.mission.root
        attrs = self.scope_attrs(root, root.children.values(), region=False)
        for node in root.walk():
            if node is root:
                continue
            if node.kind == "parallel":
                self.wire_parallel(node)
            else:
                self.wire(node)
        if "failed" in root.spec.outcomes:  # type: ignore[attr-defined]
            # Safety net: an error nobody claims (a bug, not a skill) ends the mission as failed.
            for child in root.children.values():
                self.states[state_uid(child)].to(self.states[final_uid(root, "failed")],
                                                 event="error.execution")
        self.out.order = self._document_order(root)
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


    def _document_order(self, root: StateNode) -> list[str]:
        """Chart ids in file order: each state, then its retry wait, then its scope's finals."""
        order: list[str] = []

        def visit(scope: StateNode, region: bool) -> None:
            kids = list(scope.children.values()) if not region else [scope]
            for child in kids:
                order.append(state_uid(child))
                if child.kind == "parallel":
                    for r in child.children.values():
                        order.append(region_uid(r))
                        visit(r, region=True)
                elif child.kind == "sequence":
                    visit(child, region=False)
                if child.spec.retry is not None:
                    order.append(wait_uid(child))
            order.extend(f for f, (path, _) in self.out.finals.items()
                         if path == ("/".join(kids[0].path) if region else scope.path_str))

        visit(root, region=False)
        return order


def compile_mission(mission: CheckedMission, hooks: Hooks) -> CompiledMission:
    """Build the chart class for ``mission`` with callbacks into ``hooks``. Costs a few ms."""
    return _Compiler(mission, hooks).build()
