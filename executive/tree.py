"""The checked state tree of a mission: one :class:`StateNode` per state.

Paths name states from the root down with ``/`` (``"open_cover/touch"``); the root itself
has the empty path. Routes say where each outcome of a state leads: to a sibling state, to
an outcome of the enclosing state, or nowhere (a ``preempted`` that an ancestor handles).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

from pydantic import BaseModel

from executive.mission import StateBase
from executive.yamlsrc import KeyPath

Kind = Literal["skill", "sequence", "parallel"]


@dataclass(frozen=True)
class Route:
    """Where an outcome leads: ``to`` is a sibling's name (``kind == "sibling"``) or an
    outcome of the enclosing state (``kind == "parent"``)."""

    kind: Literal["sibling", "parent"]
    to: str


@dataclass(eq=False)
class StateNode:
    """One state of the mission.

    Attributes:
        name: the state's name in its scope (root: the mission name).
        path: names from the root down, root excluded.
        kind: skill, sequence or parallel.
        spec: the validated state model.
        key_path: where the state sits in the YAML document.
        parent: the enclosing state, None for the root.
        children: child states (sequence) or regions (parallel), in file order.
        skill_cls / params: the skill class and its validated params (skill states).
        routes: outcome -> Route, filled by the checks.
    """

    name: str
    path: tuple[str, ...]
    kind: Kind
    spec: StateBase
    key_path: KeyPath
    parent: StateNode | None = None
    children: dict[str, StateNode] = field(default_factory=dict)
    skill_cls: Any = None
    params: BaseModel | None = None
    routes: dict[str, Route] = field(default_factory=dict)

    @property
    def path_str(self) -> str:
        return "/".join(self.path)

    @property
    def label(self) -> str:
        """How messages name the state."""
        return f"'{self.path_str}'" if self.path else "the root state"

    @property
    def uid(self) -> str:
        """Identifier for the statechart (unique in the mission)."""
        return "__".join(self.path) if self.path else "root"

    @property
    def is_region(self) -> bool:
        return self.parent is not None and self.parent.kind == "parallel"

    def declared_outcomes(self) -> tuple[str, ...]:
        """Outcomes the state can end with: the skill's (with ``failed``) or the declared ones,
        plus ``timeout`` when ``timeout_s`` is set."""
        if self.kind == "skill":
            outs = tuple(self.skill_cls.all_outcomes()) if self.skill_cls else ()
        else:
            outs = tuple(getattr(self.spec, "outcomes", ()))
        if self.spec.timeout_s is not None and "timeout" not in outs:
            outs += ("timeout",)
        return outs

    def retry_outcomes(self) -> tuple[str, ...]:
        """Outcomes that trigger a retry (empty without a retry policy)."""
        retry = self.spec.retry
        if retry is None:
            return ()
        if retry.on is not None:
            return tuple(retry.on)
        return ("failed", "timeout") if self.spec.timeout_s is not None else ("failed",)

    def walk(self) -> Iterator[StateNode]:
        """This state and all below it, depth first, in file order."""
        yield self
        for child in self.children.values():
            yield from child.walk()

    def initial_child(self) -> StateNode | None:
        """The child entered first (sequence), None for leaves and parallels."""
        if self.kind != "sequence" or not self.children:
            return None
        initial = getattr(self.spec, "initial", None)
        return self.children.get(initial) if initial else next(iter(self.children.values()))

    def leaves(self) -> Iterator[StateNode]:
        """Skill states at or below this one."""
        return (n for n in self.walk() if n.kind == "skill")
