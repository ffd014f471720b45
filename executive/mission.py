"""The mission file's structure: pydantic models for each section and each kind of state.

A mission file (YAML) holds ``name``, ``version``, ``robot`` (backend, control rate, backend
settings), ``limits``, an initial ``blackboard`` and a ``root`` sequence. A state is one of:

- a **skill state**: ``skill``, ``params``, optional ``timeout_s``, ``retry``, and ``on``
  mapping the skill's outcomes to sibling states or to outcomes of the enclosing state;
- a **sequence** (compound) state: ``states`` (children, first one entered unless
  ``initial`` names another), its own ``outcomes`` and ``on``;
- a **parallel** state: ``parallel`` (regions that run together), ``outcomes``, the rule
  ``done_when`` (``all`` regions finished, or the ``first`` one), and ``interrupt_on``
  (outcomes that end it at once when any region reaches them).

Child states are kept as raw mappings here; :mod:`executive.load` validates them one by one so
that an error in one state does not hide errors in others.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from executive.params import StrictModel, param

NAME_PATTERN = r"^[a-z][a-z0-9_]*$"
"""State names, outcome names, skill names and blackboard keys: lower snake case."""


Strict = StrictModel
"""Unknown keys refused, no silent type coercion, no NaN/inf (:data:`executive.params.STRICT_CONFIG`)."""


class WorkspaceSpec(Strict):
    """The box the TCP must stay in, in the robot base frame."""

    min_m: tuple[float, float, float] = Field((-0.9, -0.9, -0.05), description="lower corner x, y, z (m)")
    max_m: tuple[float, float, float] = Field((0.9, 0.9, 1.0), description="upper corner x, y, z (m)")

    @model_validator(mode="after")
    def _ordered(self) -> WorkspaceSpec:
        if any(lo >= hi for lo, hi in zip(self.min_m, self.max_m, strict=True)):
            raise ValueError(f"expected min_m < max_m on every axis, found min_m={list(self.min_m)}, "
                             f"max_m={list(self.max_m)}")
        return self


class LimitsSpec(Strict):
    """Safety limits, enforced by the hardware layer of every backend."""

    max_force_n: float = param(150.0, unit="N", gt=0, le=1000, doc="protective stop above this |F|")
    max_torque_nm: float = param(15.0, unit="N m", gt=0, le=100, doc="protective stop above this |M|")
    max_tcp_speed_mps: float = param(0.25, unit="m/s", gt=0, le=1.0, doc="largest commanded TCP speed")
    max_tcp_accel_mps2: float = param(1.0, unit="m/s^2", gt=0, le=10.0, doc="largest commanded TCP acceleration")
    max_tcp_angular_speed_radps: float = param(1.0, unit="rad/s", gt=0, le=3.2, doc="largest TCP angular speed")
    max_joint_speed_radps: float = param(1.0, unit="rad/s", gt=0, le=3.2, doc="largest joint speed")
    workspace_m: WorkspaceSpec = Field(default_factory=lambda: WorkspaceSpec(), description="allowed TCP box (m)")


class RobotSpec(Strict):
    """Which backend runs the mission and how."""

    backend: str = Field("sim", description="backend name: mock, sim, ur or a plugin's")
    rate_hz: float = param(125.0, unit="Hz", ge=1, le=500, doc="control loop rate")
    settings: dict[str, Any] = Field(default_factory=dict, description="backend settings (see the backend)")


class RetrySpec(Strict):
    """Run a state again when it ends with one of ``on``, up to ``max_attempts`` in all."""

    max_attempts: int = Field(ge=1, le=100, description="attempts in all, the first included")
    delay_s: float = param(0.0, unit="s", ge=0, le=3600, doc="wait between attempts")
    on: list[str] | None = Field(None, min_length=1, description="outcomes that trigger a retry "
                                 "(default: failed, and timeout when the state has timeout_s)")


class StateBase(Strict):
    """Keys every kind of state accepts."""

    description: str = Field("", description="free text shown in graphs and recordings")
    timeout_s: float | None = param(None, unit="s", gt=0, le=86400, doc="end with 'timeout' after this long")
    retry: RetrySpec | None = Field(None, description="retry policy")
    on: dict[str, str] = Field(default_factory=dict, description="outcome -> sibling state or parent outcome")


class SkillStateSpec(StateBase):
    """A leaf state that runs one skill."""

    skill: str = Field(description="installed skill name (see `chargehand skills`)")
    params: dict[str, Any] = Field(default_factory=dict, description="the skill's parameters")


class SequenceSpec(StateBase):
    """A compound state: children run one after another as their outcomes lead."""

    states: dict[str, Any] = Field(min_length=1, description="child states by name")
    outcomes: list[str] = Field(min_length=1, description="outcomes this state can end with")
    initial: str | None = Field(None, description="first child (default: the first listed)")


class ParallelSpec(StateBase):
    """A parallel state: every region runs at the same time."""

    parallel: dict[str, Any] = Field(min_length=1, description="regions by name")
    outcomes: list[str] = Field(min_length=1, description="outcomes, in priority order")
    done_when: Literal["all", "first"] = Field(
        "all", description="'all': when every region has finished; 'first': when one has")
    interrupt_on: list[str] | None = Field(
        None, description="outcomes that end the state as soon as any region reaches them "
                          "(default: 'failed' if declared)")


class MissionSpec(Strict):
    """The top level of a mission file."""

    name: str = Field(pattern=NAME_PATTERN, description="mission name (lower snake case)")
    version: int | str = Field(description="the mission's own version")
    description: str = Field("", description="free text")
    robot: RobotSpec = Field(default_factory=lambda: RobotSpec())
    limits: LimitsSpec = Field(default_factory=lambda: LimitsSpec())
    blackboard: dict[str, Any] = Field(default_factory=dict, description="initial blackboard values")
    root: dict[str, Any] = Field(description="the root sequence state")


STATE_KINDS: dict[str, type[StateBase]] = {
    "skill": SkillStateSpec,
    "sequence": SequenceSpec,
    "parallel": ParallelSpec,
}
"""Kind of a state -> its model. The kind is told by the key present: skill, states, parallel."""

KIND_KEYS = {"skill": "skill", "states": "sequence", "parallel": "parallel"}
