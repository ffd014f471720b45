"""The skills a run has active, and the visits it made to its leaf states.

:class:`ActiveSkills` starts, ticks and stops skill instances for the runner, turning every
exception and every contract breach into a ``failed`` outcome with a reason, and giving each
skill a :class:`~executive.skill.SkillContext` whose robot reports commands it refused.
:class:`Visits` keeps one :class:`~executive.observers.base.Visit` per stay in a leaf state.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from executive.blackboard import Blackboard
from executive.errors import SkillContractError
from executive.mission import LimitsSpec
from executive.observers.base import Visit
from executive.skill import FAILED, RUNNING, Done, Skill, SkillContext
from executive.telemetry import Record
from executive.tree import SkillNode

_NOT_COMMANDS = frozenset({"state", "capture"})
"""Robot methods that are readings, not commands: their exceptions are the skill's to handle."""


class RefusingRobot:
    """Wraps the backend's robot for one skill: a command the robot refuses (it raises, e.g. a
    limit violation) is remembered in :attr:`refused`, then re-raised to the skill. The state
    then fails, whatever the skill does with the exception."""

    __slots__ = ("_robot", "refused")

    def __init__(self, robot: Any) -> None:
        self._robot = robot
        self.refused: str | None = None

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._robot, name)
        if not callable(attr) or name in _NOT_COMMANDS or name.startswith("_"):
            return attr

        def call(*args: Any, **kwargs: Any) -> Any:
            try:
                return attr(*args, **kwargs)
            except Exception as exc:
                self.refused = f"{name}() refused: {type(exc).__name__}: {exc}"
                raise

        return call


@dataclass
class _Active:
    node: SkillNode
    skill: Skill[Any]
    ctx: SkillContext
    robot: RefusingRobot
    start_failed: bool = False


class ActiveSkills:
    """Skill instances of one run (one per skill state) and the active ones.

    Args:
        robot: the backend's robot; blackboard: the run's blackboard; limits: the mission's.
        now_s: the run clock; log(level, text, state) and publish(record): to the observers.
        realtime: the run is paced by the wall clock (:attr:`SkillContext.realtime`).
    """

    def __init__(self, robot: Any, blackboard: Blackboard, limits: LimitsSpec, now_s: Callable[[], float],
                 log: Callable[[str, str, str], None], publish: Callable[[Record], None],
                 realtime: bool = False) -> None:
        self._robot, self._bb, self._limits = robot, blackboard, limits
        self._realtime = realtime
        self._now_s, self._log, self._publish = now_s, log, publish
        self._skills: dict[SkillNode, Skill[Any]] = {}
        self._active: dict[SkillNode, _Active] = {}
        self.refusals: list[tuple[SkillNode, str]] = []
        """Every command the robot refused, with the state that sent it."""

    def instantiate(self, nodes: list[SkillNode]) -> None:
        """Create one skill instance per state, with its validated params (once per run)."""
        for node in nodes:
            assert node.skill_cls is not None and node.params is not None
            self._skills[node] = node.skill_cls(node.params)

    def __contains__(self, node: object) -> bool:
        return node in self._active

    def __len__(self) -> int:
        return len(self._active)

    def start(self, node: SkillNode, attempt: int) -> BaseException | None:
        """Start the skill of ``node``; returns the exception its ``start`` raised, if any."""
        skill = self._skills[node]
        assert node.skill_cls is not None and node.params is not None
        robot = RefusingRobot(self._robot)
        view = self._bb.view(node.path_str, node.skill_cls.blackboard_reads(node.params),
                             node.skill_cls.blackboard_writes(node.params))
        path = node.path_str
        log = self._log
        ctx = SkillContext(robot=robot, blackboard=view, limits=self._limits, state_path=path,
                           now_s=self._now_s, log=lambda level, text: log(level, text, path),
                           publish=self._publish, attempt=attempt, realtime=self._realtime)
        act = self._active[node] = _Active(node, skill, ctx, robot)
        try:
            skill.start(ctx)
        except Exception as exc:
            act.start_failed = True
            if robot.refused is not None:
                self.refusals.append((node, robot.refused))
            return exc
        return None

    def active_nodes(self) -> list[SkillNode]:
        """The active skill states, in activation order (a snapshot)."""
        return list(self._active)

    def ready(self, node: SkillNode) -> bool:
        """True when ``node`` is still active and its ``start`` did not fail (a failed start
        waits for its routing, not for ticks)."""
        act = self._active.get(node)
        return act is not None and not act.start_failed

    def tick(self, node: SkillNode) -> Done | None:
        """Tick the skill of an active ``node``: None while it runs, else how it finished
        (exceptions, refused robot commands and contract breaches are ``failed``)."""
        act = self._active[node]
        try:
            status = act.skill.tick(act.ctx)
        except Exception as exc:
            status = Done(FAILED, f"{type(exc).__name__} in tick(): {exc}")
        if act.robot.refused is not None:
            refused, act.robot.refused = act.robot.refused, None
            self.refusals.append((act.node, refused))
            return Done(FAILED, f"the robot refused a command: {refused}")
        if status is RUNNING:
            return None
        if isinstance(status, Done):
            if status.outcome in act.skill.all_outcomes():
                return status
            return Done(FAILED, f"skill '{act.skill.name}' returned undeclared outcome "
                                f"'{status.outcome}'; declared: {', '.join(act.skill.all_outcomes())}")
        err = SkillContractError(f"skill '{act.skill.name}' tick() returned {status!r}; expected "
                                 "RUNNING or Done(outcome)")
        return Done(FAILED, str(err))

    def stop(self, node: SkillNode) -> Exception | None:
        """Stop the skill of ``node`` if active; returns the exception its ``stop`` raised."""
        act = self._active.pop(node, None)
        if act is None:
            return None
        try:
            act.skill.stop(act.ctx)
        except Exception as exc:
            return exc
        return None

    def stop_all(self) -> list[tuple[SkillNode, Exception]]:
        """Stop every active skill; returns the ``stop`` exceptions."""
        errors = []
        for node in list(self._active):
            exc = self.stop(node)
            if exc is not None:
                errors.append((node, exc))
        return errors


class Visits:
    """Stays in leaf states: opened on entry, closed on exit with how they ended."""

    def __init__(self) -> None:
        self._open: dict[object, tuple[float, str]] = {}
        self.done: list[Visit] = []

    def open(self, key: object, label: str, now_s: float) -> None:
        self._open[key] = (now_s, label)

    def close(self, key: object, now_s: float, outcome: str, reason: str) -> None:
        if key in self._open:
            start, label = self._open.pop(key)
            self.done.append(Visit(label, start, now_s, outcome, reason))

    def close_all(self, now_s: float, outcome: str, reason: str) -> None:
        for key in list(self._open):
            self.close(key, now_s, outcome, reason)
