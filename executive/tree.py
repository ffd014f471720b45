"""The checked state tree of a mission: one typed node per state.

Paths name states from the root down with ``/`` (``"open_cover/touch"``); the root itself has
the empty path. A node is a :class:`SkillNode`, a :class:`SequenceNode` or a
:class:`ParallelNode`, each carrying its validated spec. Where each outcome leads (a
:class:`Route`) is not stored on the nodes: the checks compute it and the checked mission
carries it (:class:`Routes`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from pydantic import BaseModel

from executive.mission import ParallelSpec, SequenceSpec, SkillStateSpec, StateBase
from executive.skill import FAILED, Skill
from executive.yamlsrc import KeyPath


@dataclass(frozen=True)
class Route:
    """Where an outcome leads: ``to`` is a sibling's name (``kind == "sibling"``) or an
    outcome of the enclosing state (``kind == "parent"``)."""

    kind: Literal["sibling", "parent"]
    to: str


@dataclass(eq=False)
class StateNode:
    """One state of the mission (use the subclasses).

    Attributes:
        name: the state's name in its scope (root: the mission name).
        path: names from the root down, root excluded.
        spec: the validated state model.
        key_path: where the state sits in the YAML document.
        parent: the enclosing state, None for the root.
        children: child states (sequence) or regions (parallel), in file order.
    """

    KIND: ClassVar[str] = "state"
    """How messages name this kind of state."""

    name: str
    path: tuple[str, ...]
    spec: StateBase
    key_path: KeyPath
    parent: CompositeNode | None = None
    children: dict[str, StateNode] = field(default_factory=dict)

    @property
    def path_str(self) -> str:
        return "/".join(self.path)

    @property
    def label(self) -> str:
        """How messages name the state."""
        return f"'{self.path_str}'" if self.path else "the root state"

    def own_outcomes(self) -> tuple[str, ...]:
        """Outcomes before ``timeout``: the skill's (with ``failed``) or the declared ones."""
        raise NotImplementedError

    def declared_outcomes(self) -> tuple[str, ...]:
        """Outcomes the state can end with, plus ``timeout`` when ``timeout_s`` is set."""
        outs = self.own_outcomes()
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
        return (FAILED, "timeout") if self.spec.timeout_s is not None else (FAILED,)

    def walk(self) -> Iterator[StateNode]:
        """This state and all below it, depth first, in file order."""
        yield self
        for child in self.children.values():
            yield from child.walk()

    def leaves(self) -> Iterator[SkillNode]:
        """Skill states at or below this one."""
        return (n for n in self.walk() if isinstance(n, SkillNode))

    def region_of(self) -> StateNode | None:
        """The region (direct child of a parallel state) this state is in, else None."""
        node: StateNode = self
        while node.parent is not None:
            if isinstance(node.parent, ParallelNode):
                return node
            node = node.parent
        return None


@dataclass(eq=False)
class SkillNode(StateNode):
    """A leaf state that runs one skill.

    Attributes:
        skill_cls: the skill class (None when the skill name is unknown: never in a checked
            mission).
        params: the skill's validated parameters (None while unchecked).
    """

    KIND: ClassVar[str] = "skill"

    spec: SkillStateSpec
    skill_cls: type[Skill[Any]] | None = None
    params: BaseModel | None = None

    def own_outcomes(self) -> tuple[str, ...]:
        return tuple(self.skill_cls.all_outcomes()) if self.skill_cls else ()


@dataclass(eq=False)
class CompositeNode(StateNode):
    """A state with children: a sequence or a parallel state."""

    spec: SequenceSpec | ParallelSpec

    def own_outcomes(self) -> tuple[str, ...]:
        return tuple(self.spec.outcomes)


@dataclass(eq=False)
class SequenceNode(CompositeNode):
    """A compound state: children run one after another as their outcomes lead."""

    KIND: ClassVar[str] = "sequence"

    spec: SequenceSpec

    def initial_child(self) -> StateNode | None:
        """The child entered first."""
        if not self.children:
            return None
        initial = self.spec.initial
        return self.children.get(initial) if initial else next(iter(self.children.values()))


@dataclass(eq=False)
class ParallelNode(CompositeNode):
    """A parallel state: every region (child) runs at the same time."""

    KIND: ClassVar[str] = "parallel"

    spec: ParallelSpec

    def early_outcomes(self) -> tuple[str, ...]:
        """Outcomes that end the state as soon as one region reaches them: every outcome for
        ``done_when: first``, else ``interrupt_on`` (default ``failed`` if declared)."""
        outcomes = tuple(self.spec.outcomes)
        if self.spec.done_when == "first":
            return outcomes
        if self.spec.interrupt_on is not None:
            return tuple(self.spec.interrupt_on)
        return tuple(o for o in outcomes if o == FAILED)


Routes = Mapping[StateNode, Mapping[str, Route]]
"""Outcome -> route for every state below the root, as the checks computed them."""
