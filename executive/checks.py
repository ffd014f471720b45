"""Semantic checks of a state tree: outcome wiring, reachability, blackboard data flow.

Rules (documented for mission authors in the README):

- Every outcome a state can end with leads somewhere: ``on: {outcome: target}`` names a
  sibling state or an outcome of the enclosing state. An outcome left out of ``on`` goes to
  the enclosing state's outcome of the same name when there is one (``failed`` bubbles up);
  ``timeout`` left out goes where ``failed`` goes; ``preempted`` left out is handled by the
  nearest enclosing state that handles it.
- Regions of a parallel state lead only to the parallel state's outcomes.
- Every state is reachable from its sequence's initial state, and every declared outcome of a
  sequence or parallel state is reached by some child.
- A skill only reads blackboard keys that the initial blackboard holds or that some state that
  can run before it (or beside it, in a parallel region) writes.
"""

from __future__ import annotations

from collections.abc import Iterator

from pydantic import BaseModel

from executive.errors import Diagnostic
from executive.mission import MissionSpec
from executive.params import unit_of
from executive.tree import ParallelNode, Route, Routes, SequenceNode, SkillNode, StateNode
from executive.validation import close_matches
from executive.yamlsrc import Locator


class _Checker:
    def __init__(self, locator: Locator) -> None:
        self.loc = locator
        self.diags: list[Diagnostic] = []
        self.routes: dict[StateNode, dict[str, Route]] = {}

    def error(self, node: StateNode, sub: tuple[str, ...], message: str, key: bool = False) -> None:
        self.diags.append(self.loc.diag(node.key_path + sub, message, key=key))

    def what(self, node: StateNode) -> str:
        if isinstance(node, SkillNode):
            return f"skill '{node.spec.skill}' in {node.label}"
        return f"{node.KIND} state {node.label}"

    def wire(self, node: StateNode) -> None:
        """Compute where each outcome of ``node`` leads (into ``self.routes``)."""
        parent = node.parent
        assert parent is not None
        outs = node.declared_outcomes()
        siblings = list(parent.children) if isinstance(parent, SequenceNode) else []
        parent_outs = list(parent.spec.outcomes)
        wired = node.spec.on
        routes = self.routes.setdefault(node, {})
        for key in wired:
            if key not in outs and key != "preempted":
                self.error(node, ("on", key), f"on: '{key}' is not an outcome of {self.what(node)}"
                           f"{close_matches(key, outs)}; its outcomes: {', '.join(outs)}, preempted",
                           key=True)
        targets = (f"sibling states: {', '.join(siblings) or 'none (regions lead only to outcomes)'}; "
                   f"outcomes of {parent.label}: {', '.join(parent_outs)}")
        for outcome in outs + ("preempted",):
            target = wired.get(outcome)
            if target is not None:
                if target in siblings:
                    routes[outcome] = Route("sibling", target)
                elif target in parent_outs:
                    routes[outcome] = Route("parent", target)
                else:
                    self.error(node, ("on", outcome),
                               f"on.{outcome}: target '{target}' of {self.what(node)} does not exist"
                               f"{close_matches(target, siblings + parent_outs)}; {targets}")
            elif outcome in parent_outs:
                routes[outcome] = Route("parent", outcome)
            elif outcome not in ("timeout", "preempted"):
                self.error(node, ("on",) if wired else (),
                           f"outcome '{outcome}' of {self.what(node)} is not wired: add "
                           f"'{outcome}: <target>' to its 'on' ({targets})")
        if "timeout" in outs and "timeout" not in routes:
            if "failed" in routes:
                routes["timeout"] = routes["failed"]
            else:
                self.error(node, ("timeout_s",), f"timeout_s: {self.what(node)} can time out but 'timeout' "
                           f"leads nowhere: wire 'timeout' (or 'failed') in its 'on' ({targets})")
        retry = node.spec.retry
        if retry is not None:
            for outcome in retry.on or ():
                if outcome not in outs:
                    self.error(node, ("retry", "on"), f"retry.on: '{outcome}' is not an outcome of "
                               f"{self.what(node)}; its outcomes: {', '.join(outs)}")

    def sequence(self, node: SequenceNode) -> None:
        initial = node.spec.initial
        if initial is not None and initial not in node.children:
            self.error(node, ("initial",), f"initial: state '{initial}' is not a child of {node.label}"
                       f"{close_matches(initial, node.children)}; children: {', '.join(node.children)}")
            return
        start = node.initial_child()
        if start is None:
            return
        seen = {start.name}
        frontier = [start]
        while frontier:
            child = frontier.pop()
            for route in self.routes[child].values():
                if route.kind == "sibling" and route.to not in seen:
                    seen.add(route.to)
                    frontier.append(node.children[route.to])
        for name, child in node.children.items():
            if name not in seen:
                self.error(child, (), f"state {child.label} is never entered: no state reachable in "
                           f"{node.label} leads to it (the first state is '{start.name}')", key=True)
        self.reached(node, [node.children[n] for n in seen])

    def parallel(self, node: ParallelNode) -> None:
        outs = list(node.spec.outcomes)
        for outcome in node.spec.interrupt_on or ():
            if outcome not in outs:
                self.error(node, ("interrupt_on",), f"interrupt_on: '{outcome}' is not an outcome of "
                           f"{node.label}; its outcomes: {', '.join(outs)}")
        self.reached(node, list(node.children.values()))

    def reached(self, node: SequenceNode | ParallelNode, children: list[StateNode]) -> None:
        reached = {r.to for c in children for r in self.routes[c].values() if r.kind == "parent"}
        for outcome in node.spec.outcomes:
            if outcome not in reached:
                self.error(node, ("outcomes",), f"outcome '{outcome}' of {node.label} is declared "
                           "but no state in it leads to it")


def entry_leaves(node: StateNode) -> set[SkillNode]:
    """Skill states entered when ``node`` is entered."""
    if isinstance(node, SkillNode):
        return {node}
    if isinstance(node, ParallelNode):
        return set().union(*(entry_leaves(r) for r in node.children.values()))
    assert isinstance(node, SequenceNode)
    first = node.initial_child()
    return entry_leaves(first) if first else set()


def next_leaves(routes: Routes, node: StateNode, outcome: str) -> set[SkillNode]:
    """Skill states that may be entered next when ``node`` ends with ``outcome``."""
    parent = node.parent
    if parent is None:
        return set()
    route = routes[node].get(outcome)
    if route is None:
        return next_leaves(routes, parent, "preempted") if outcome == "preempted" else set()
    if route.kind == "sibling":
        return entry_leaves(parent.children[route.to])
    return next_leaves(routes, parent, route.to)


def successors(root: StateNode, routes: Routes) -> dict[SkillNode, set[SkillNode]]:
    """Skill state -> the skill states that may run right after it (retries included)."""
    succ: dict[SkillNode, set[SkillNode]] = {}
    for leaf in root.leaves():
        nxt: set[SkillNode] = set()
        for outcome in leaf.declared_outcomes() + ("preempted",):
            nxt |= next_leaves(routes, leaf, outcome)
        succ[leaf] = nxt
    for node in root.walk():
        if node.spec.retry is not None:
            for leaf in node.leaves():
                succ[leaf] |= entry_leaves(node)
    return succ


def _leads_to(routes: Routes, node: StateNode, outcome: str) -> tuple[set[SkillNode], set[str]]:
    """Skill states entered next, and root outcomes reached, when ``node`` ends with
    ``outcome`` (a region's outcome continues as its parallel state's)."""
    parent = node.parent
    if parent is None:
        return set(), {outcome}
    route = routes[node].get(outcome)
    if route is None:
        return set(), set()
    if route.kind == "sibling":
        return entry_leaves(parent.children[route.to]), set()
    return _leads_to(routes, parent, route.to)


def succeeding_leaves(root: StateNode, routes: Routes, outcome: str = "succeeded") -> frozenset[SkillNode]:
    """Skill states from which the mission can still end with the root ``outcome`` (following
    every outcome but ``preempted``, retries included)."""
    leaves = list(root.leaves())
    nexts: dict[SkillNode, set[SkillNode]] = {leaf: set() for leaf in leaves}
    good: set[SkillNode] = set()
    for leaf in leaves:
        for out in leaf.declared_outcomes():
            entered, reached = _leads_to(routes, leaf, out)
            nexts[leaf] |= entered
            if outcome in reached:
                good.add(leaf)
    for node in root.walk():
        if node.spec.retry is not None:
            for leaf in node.leaves():
                nexts[leaf] |= entry_leaves(node)
    changed = True
    while changed:
        changed = False
        for leaf in leaves:
            if leaf not in good and nexts[leaf] & good:
                good.add(leaf)
                changed = True
    return frozenset(good)


def check_instant_cycles(root: StateNode, routes: Routes, locator: Locator) -> list[Diagnostic]:
    """Cycles of skill states that all end on their first tick (``min_duration_s == 0``): the
    run would spin until its time budget ran out."""
    instant = {leaf for leaf in root.leaves()
               if leaf.skill_cls is not None and leaf.params is not None
               and leaf.skill_cls.min_duration_s(leaf.params) == 0.0}
    nexts = {leaf: {n for out in leaf.declared_outcomes() for n in _leads_to(routes, leaf, out)[0]} & instant
             for leaf in instant}
    diags: list[Diagnostic] = []
    reported: set[SkillNode] = set()
    for start in sorted(instant, key=lambda n: n.path):
        cycle = _cycle_through(start, nexts)
        if cycle and not set(cycle) & reported:
            reported |= set(cycle)
            names = " -> ".join(f"'{n.path_str}'" for n in cycle)
            diags.append(locator.diag(start.key_path, f"states {names} form a cycle in which every state ends "
                                      "on its first tick (no state takes time): the run would spin until its time "
                                      "budget runs out; give one of them a duration or a way out of the cycle",
                                      key=True))
    return diags


def _cycle_through(start: SkillNode, nexts: dict[SkillNode, set[SkillNode]]) -> list[SkillNode] | None:
    """The shortest cycle from ``start`` back to itself in ``nexts`` (breadth first), or None."""
    parent: dict[SkillNode, SkillNode] = {}
    frontier = [start]
    while frontier:
        new: list[SkillNode] = []
        for node in frontier:
            for nxt in sorted(nexts[node], key=lambda n: n.path):
                if nxt is start:
                    path = [node]
                    while path[-1] is not start:
                        path.append(parent[path[-1]])
                    return [*reversed(path), start]
                if nxt not in parent:
                    parent[nxt] = node
                    new.append(nxt)
        frontier = new
    return None


def check_blackboard(root: StateNode, routes: Routes, spec: MissionSpec, locator: Locator) -> list[Diagnostic]:
    """May-written analysis: every read key has some writer that can run before the reader."""
    leaves = list(root.leaves())
    writes = {n: set(n.skill_cls.blackboard_writes(n.params)) for n in leaves if n.skill_cls and n.params}
    reads = {n: set(n.skill_cls.blackboard_reads(n.params)) for n in leaves if n.skill_cls and n.params}
    succ = successors(root, routes)
    concurrent: dict[SkillNode, set[str]] = {leaf: set() for leaf in leaves}
    for node in root.walk():
        if isinstance(node, ParallelNode):
            for region in node.children.values():
                others = set().union(*(writes[x] for r in node.children.values() if r is not region
                                       for x in r.leaves()))
                for leaf in region.leaves():
                    concurrent[leaf] |= others
    initial = set(spec.blackboard)
    before: dict[SkillNode, set[str]] = {leaf: set(concurrent[leaf]) for leaf in leaves}
    for leaf in entry_leaves(root):
        before[leaf] |= initial
    changed = True
    while changed:
        changed = False
        for leaf in leaves:
            out = before[leaf] | writes[leaf]
            for nxt in succ[leaf]:
                if not out <= before[nxt]:
                    before[nxt] |= out
                    changed = True
    diags = []
    for leaf in leaves:
        for key in sorted(reads[leaf] - before[leaf]):
            writers = [w.label for w in leaves if key in writes[w]]
            diags.append(locator.diag(
                leaf.key_path + ("skill",),
                f"state {leaf.label} (skill '{leaf.spec.skill}') reads blackboard key '{key}', but "
                f"no state that can run before it writes it (written by: {', '.join(writers) or 'no state'}; "
                f"initial blackboard keys: {', '.join(sorted(initial)) or 'none'})"))
    return diags


_LIMITED_UNITS = {  # param unit -> (limit field, how the hardware treats a larger value)
    "m/s": ("max_tcp_speed_mps", "the hardware would refuse the move"),
    "m/s^2": ("max_tcp_accel_mps2", "the hardware would refuse the move"),
    "rad/s": ("max_joint_speed_radps", "the hardware would refuse the move"),
    "N": ("max_force_n", "the protective stop would trip first"),
}


def _limited_values(model: BaseModel, prefix: str) -> Iterator[tuple[str, str, float]]:
    """(dotted name, unit, value) of every number param with a limited unit, nested too."""
    for name, info in type(model).model_fields.items():
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            yield from _limited_values(value, f"{prefix}{name}.")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            unit = unit_of(info)
            if unit in _LIMITED_UNITS:
                yield f"{prefix}{name}", unit, float(value)


def _param_path(dotted: str) -> tuple[str | int, ...]:
    """``"a.b[2]"`` -> ``("a", "b", 2)``: a parameter name as a key path."""
    out: list[str | int] = []
    for part in dotted.split("."):
        name, *indexes = part.replace("]", "").split("[")
        out.append(name)
        out.extend(int(i) for i in indexes)
    return tuple(out)


def check_limits(root: StateNode, spec: MissionSpec, locator: Locator) -> list[Diagnostic]:
    """Skill params that the mission's own limits make impossible (a speed above
    ``max_tcp_speed_mps``, a force threshold the protective stop trips before, a target the
    skill says is out of reach: :meth:`executive.skill.Skill.check_params`)."""
    diags = []
    for leaf in root.leaves():
        if leaf.params is None or leaf.skill_cls is None:
            continue
        for name, problem in leaf.skill_cls.check_params(leaf.params, spec.limits):
            diags.append(locator.diag(leaf.key_path + ("params", *_param_path(name)),
                                      f"state {leaf.label} (skill '{leaf.spec.skill}'): params.{name}: {problem}"))
        for name, unit, value in _limited_values(leaf.params, ""):
            field, why = _LIMITED_UNITS[unit]
            limit = getattr(spec.limits, field)
            too_big = value >= limit if unit == "N" else value > limit
            if too_big:
                word = "is not below" if unit == "N" else "exceeds"
                diags.append(locator.diag(
                    leaf.key_path + ("params", *name.split(".")),
                    f"state {leaf.label} (skill '{leaf.spec.skill}'): params.{name}: {value:g} {unit} {word} "
                    f"limits.{field} = {limit:g} {unit}; {why}"))
    return diags


def check_tree(root: SequenceNode, spec: MissionSpec, locator: Locator) -> tuple[Routes, list[Diagnostic]]:
    """Every semantic check of the tree. Returns the routes (where each outcome of each state
    leads) and the problems found (empty when the tree is sound)."""
    checker = _Checker(locator)
    for node in root.walk():
        if node.parent is not None:
            checker.wire(node)
    for node in root.walk():
        if isinstance(node, SequenceNode):
            checker.sequence(node)
        elif isinstance(node, ParallelNode):
            checker.parallel(node)
    routes = checker.routes
    if checker.diags:
        return routes, checker.diags
    return routes, (check_limits(root, spec, locator) + check_blackboard(root, routes, spec, locator)
                    + check_instant_cycles(root, routes, locator))
