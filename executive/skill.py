"""The skill contract: a small lifecycle in the spirit of py_trees.

A skill is a class with a ``name``, a pydantic ``Params`` model (types, units, ranges,
defaults), the ``outcomes`` it can finish with, and the blackboard keys it ``reads`` and
``writes``. The runner drives it:

- ``__init__(params)``: once per run, with validated parameters. No robot access here.
- ``start(ctx)``: each time its state is entered (again on a retry). Sends goals; must not block.
- ``tick(ctx) -> RUNNING | Done(outcome)``: every control period while active. Must not block.
- ``stop(ctx)``: when its state is exited for any reason (outcome, preemption, timeout, a
  sibling region finishing). Must be idempotent and leave the robot safe (stopped or holding).

Every skill can also finish with ``failed``; an exception raised from ``start`` or ``tick``
becomes ``failed`` with the exception text as the reason.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Final, Generic, Literal, TypeVar

from pydantic import BaseModel

from executive.params import StrictModel

if TYPE_CHECKING:
    from executive.blackboard import BlackboardView
    from executive.mission import LimitsSpec
    from executive.telemetry import Record

FAILED: Final = "failed"
"""The outcome every skill has: exceptions, faults and explicit failures."""


class _Running:
    """The status of a skill that has not finished. Use the singleton :data:`RUNNING`."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "RUNNING"


RUNNING: Final = _Running()


@dataclass(frozen=True, slots=True)
class Done:
    """A finished skill: ``outcome`` is one of its declared outcomes (or ``failed``);
    ``reason`` is a human-readable explanation kept in logs and recordings."""

    outcome: str
    reason: str = ""


Status = _Running | Done


@dataclass(frozen=True, slots=True)
class GuardedMotion:
    """A motion a skill makes that may run into contact and is ended by a force threshold.

    The loader checks every one against the backend's contact stiffness and the mission's
    force limit (``threshold + stiffness * travel before the stop <= limits.max_force_n``), so
    a guard holds at every allowed control rate.

    Attributes:
        speed_mps: the motion's speed, m/s.
        threshold_n: |F| that ends it, N.
        checked_by: ``"hardware"``: the robot's own guard (``stop_on_force_n``), checked at
            the backend's guard rate; ``"tick"``: the skill reads the force in ``tick()``,
            once per control period.
        speed_param: the parameter (dotted path) the speed comes from, for messages.
        travel_m: the longest the motion can go into contact (e.g. one step), m; None when
            unbounded.
    """

    speed_mps: float
    threshold_n: float
    checked_by: Literal["hardware", "tick"]
    speed_param: str
    travel_m: float | None = None


class SkillParams(StrictModel):
    """Base for skill parameter models: unknown keys refused, no silent type coercion, no NaN
    or infinity (:data:`executive.params.STRICT_CONFIG`)."""


class NoParams(SkillParams):
    """Parameters of a skill that takes none."""


@dataclass
class SkillContext:
    """What a running skill may use. One per active skill state.

    Attributes:
        robot: the backend's robot interface (``hardware.interface.Robot`` for real backends).
        blackboard: the run's blackboard, limited to the keys the skill declared.
        limits: the mission's safety limits (already enforced by the hardware layer).
        state_path: the skill state's path in the mission, e.g. ``"open_cover/touch"``.
        now_s: returns the run's clock (simulated or wall), seconds. Non-blocking.
        log: ``log(level, text)`` records a message (``level`` in debug/info/warning/error).
        publish: ``publish(record)`` streams a telemetry record to the observers.
        attempt: 1 on the first entry of the state, 2 on the first retry, ...
        realtime: True on a run paced by the wall clock (a real robot, ``--realtime``): a tick
            must then never wait for perception (a camera frame, a detection): it starts the
            work on a worker and polls it on later ticks. False on an as-fast-as-possible
            simulation, where simulated time stands still while a tick blocks: there the work
            runs inside the tick, which keeps a seed's run deterministic.
        extras: anything else the runner passes on.
    """

    robot: Any
    blackboard: BlackboardView
    limits: LimitsSpec
    state_path: str
    now_s: Callable[[], float]
    log: Callable[[str, str], None]
    publish: Callable[[Record], None]
    attempt: int = 1
    realtime: bool = False
    extras: dict[str, Any] = field(default_factory=dict)


P = TypeVar("P", bound=BaseModel)


class Skill(Generic[P]):
    """Base class of every skill. Subclasses set the class attributes and override hooks.

    Class attributes:
        name: the name missions use (``skill: name``); equals the entry-point name.
        Params: the pydantic parameter model (see :func:`executive.params.param`).
        outcomes: outcomes the skill can end with (``failed`` is implicit).
        failures: which of them mean the goal was not reached (reported as the failing state).
        reads / writes: blackboard keys (see :meth:`blackboard_reads` for param-named keys).

    Typed params: ``class Wait(Skill[WaitParams]): Params = WaitParams``.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type[BaseModel]] = NoParams
    outcomes: ClassVar[tuple[str, ...]] = ("succeeded",)
    failures: ClassVar[tuple[str, ...]] = ()
    reads: ClassVar[tuple[str, ...]] = ()
    writes: ClassVar[tuple[str, ...]] = ()

    def __init__(self, params: P) -> None:
        self.params: P = params

    @classmethod
    def all_outcomes(cls) -> tuple[str, ...]:
        """Declared outcomes plus the implicit ``failed``."""
        return cls.outcomes + (() if FAILED in cls.outcomes else (FAILED,))

    @classmethod
    def blackboard_reads(cls, params: BaseModel) -> frozenset[str]:
        """Keys this skill reads with these params. Override when a param names a key."""
        return frozenset(cls.reads)

    @classmethod
    def blackboard_writes(cls, params: BaseModel) -> frozenset[str]:
        """Keys this skill writes with these params. Override when a param names a key."""
        return frozenset(cls.writes)

    @classmethod
    def guarded_motions(cls, params: BaseModel) -> Sequence[GuardedMotion]:
        """The motions into possible contact this skill makes with these params (checked at
        load time against the backend's contact stiffness). Override when the skill moves
        toward contact and relies on a force threshold."""
        return ()

    @classmethod
    def min_duration_s(cls, params: BaseModel) -> float | None:
        """The least run time a state of this skill takes with these params, s: ``0.0`` when it
        may end on its first tick (a zero-length wait), None when unknown (the default; taken
        as "takes time"). The loader refuses cycles of states that all end at once."""
        return None

    @classmethod
    def check_params(cls, params: BaseModel, limits: LimitsSpec) -> Sequence[tuple[str, str]]:
        """Problems of these params under the mission's ``limits`` that the types cannot see
        (a target outside the workspace box, a joint target out of range), as
        ``(dotted param name, "expected ..., found ...")``. Checked at load time, before anything
        moves. Override when a param is a target the robot will be sent to."""
        return ()

    @classmethod
    def preload(cls, params: BaseModel) -> None:
        """Load what a state of this skill needs (a model, templates) before the run starts, so
        that ``start`` never stalls the control cycle. The runner calls it once per state, before
        the first motion; an exception ends the run before anything moves. Blocks. Default:
        nothing."""

    @classmethod
    def contract_example(cls) -> tuple[dict[str, Any], dict[str, Any]]:
        """Example ``(params, blackboard)`` the skill contract test runs the skill with.
        Override when the skill has required params or reads blackboard keys."""
        return {}, {}

    @classmethod
    def summary(cls) -> str:
        """First paragraph of the class docstring, on one line."""
        doc = (cls.__doc__ or "").strip()
        return " ".join(doc.split("\n\n")[0].split())

    def start(self, ctx: SkillContext) -> None:
        """Called when the state is entered. Must not block."""

    def tick(self, ctx: SkillContext) -> Status:
        """Called every control period while active. Must not block."""
        raise NotImplementedError(f"skill '{self.name}' does not implement tick()")

    def stop(self, ctx: SkillContext) -> None:
        """Called on exit for any reason. Idempotent; leaves the robot safe."""
