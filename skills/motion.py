"""Generic motion skills: joint moves, moves to a pose, relative (optionally guarded) moves."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import BaseModel, model_validator
from scipy.spatial.transform import Rotation

from executive.mission import LimitsSpec
from executive.params import AccelMps2, ForceN, JointAccelRadps2, JointSpeedRadps, SpeedMps, param
from executive.skill import FAILED, RUNNING, Done, GuardedMotion, Skill, SkillContext, SkillParams, Status
from hardware.interface import MotionStatus, StopCause
from hardware.kinematics import UR5_JOINT_LIMITS_RAD
from skills.common import FrozenFtCheck, Vec3, Vec6, force_norm, motion_done, stop_if_moving


class MotionSkill(Skill):
    """Base of skills that send one motion command in ``start``: done when the motion is,
    'failed' on a protective stop or an unexpected stop; ``stop`` brakes a running motion."""

    outcomes: ClassVar[tuple[str, ...]] = ("succeeded",)

    def tick(self, ctx: SkillContext) -> Status:
        return motion_done(ctx.robot.state(), self.name) or RUNNING

    def stop(self, ctx: SkillContext) -> None:
        stop_if_moving(ctx.robot)


class MoveJointsParams(SkillParams):
    q_rad: Vec6 = param(unit="rad", doc="target joint angles (shoulder pan ... wrist 3)")
    speed_radps: JointSpeedRadps = param(0.5, doc="joint speed")
    accel_radps2: JointAccelRadps2 = param(1.0, doc="joint acceleration")


class MoveJoints(MotionSkill):
    """Move to a joint posture (joint-space move)."""

    name = "move_joints"
    Params = MoveJointsParams

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        return {"q_rad": [3.404, -2.0, 2.2, -3.267, -1.8332, 0.0], "speed_radps": 1.0}, {}

    @classmethod
    def check_params(cls, params: BaseModel, limits: LimitsSpec) -> list[tuple[str, str]]:
        assert isinstance(params, MoveJointsParams)
        for i, (q, (lo, hi)) in enumerate(zip(params.q_rad, UR5_JOINT_LIMITS_RAD, strict=True)):
            if not lo <= q <= hi:
                return [(f"q_rad[{i}]", f"expected a joint angle in [{lo:.4f}, {hi:.4f}] rad, found {q:g}")]
        return []

    def start(self, ctx: SkillContext) -> None:
        p = self.params
        ctx.robot.move_joints(np.asarray(p.q_rad, float), p.speed_radps, p.accel_radps2)


class MoveToPoseParams(SkillParams):
    position_m: Vec3 | None = param(None, unit="m", doc="target TCP position in base")
    rotvec_rad: Vec3 | None = param(None, unit="rad", doc="target TCP orientation (rotation vector) in base")
    pose_key: str | None = param(None, doc="blackboard key holding the target pose (4x4, base)")
    offset_m: Vec3 = param((0.0, 0.0, 0.0), unit="m", doc="offset applied in the target frame")
    speed_mps: SpeedMps = param(0.1, doc="TCP speed")
    accel_mps2: AccelMps2 = param(0.5, doc="TCP acceleration")

    @model_validator(mode="after")
    def _one_source(self) -> MoveToPoseParams:
        absolute = self.position_m is not None
        if absolute == (self.pose_key is not None):
            raise ValueError("expected either position_m (with optional rotvec_rad) or pose_key, found "
                             + ("both" if absolute else "neither"))
        if self.rotvec_rad is not None and not absolute:
            raise ValueError("rotvec_rad goes with position_m, not with pose_key")
        return self


class MoveToPose(MotionSkill):
    """Straight-line TCP move to a pose given in the params or read from the blackboard."""

    name = "move_to_pose"
    Params = MoveToPoseParams

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        target = np.eye(4)
        target[:3, :3] = Rotation.from_rotvec([0.0, np.pi / 2, 0.0]).as_matrix()
        target[:3, 3] = (0.45, 0.15, 0.5)
        return {"pose_key": "target"}, {"target": target}

    @classmethod
    def blackboard_reads(cls, params: BaseModel) -> frozenset[str]:
        assert isinstance(params, MoveToPoseParams)  # the registry passes this skill's own Params
        return frozenset([params.pose_key]) if params.pose_key else frozenset()

    @classmethod
    def check_params(cls, params: BaseModel, limits: LimitsSpec) -> list[tuple[str, str]]:
        assert isinstance(params, MoveToPoseParams)
        if params.position_m is None:
            return []
        box = limits.workspace_m
        for i, axis in enumerate("xyz"):
            if not box.min_m[i] <= params.position_m[i] <= box.max_m[i]:
                return [(f"position_m[{i}]", f"expected {axis} inside limits.workspace_m [{box.min_m[i]:g}, "
                                             f"{box.max_m[i]:g}] m, found {params.position_m[i]:g} m")]
        return []

    def start(self, ctx: SkillContext) -> None:
        p = self.params
        if p.pose_key is not None:
            target = np.asarray(ctx.blackboard[p.pose_key], float)
        else:
            target = ctx.robot.state().tcp2base.copy()
            target[:3, 3] = p.position_m
            if p.rotvec_rad is not None:
                target[:3, :3] = Rotation.from_rotvec(p.rotvec_rad).as_matrix()
        target = target.copy()
        target[:3, 3] += target[:3, :3] @ np.asarray(p.offset_m)
        ctx.robot.move_linear(target, p.speed_mps, p.accel_mps2)


class MoveRelativeParams(SkillParams):
    offset_m: Vec3 = param(unit="m", doc="translation to add")
    frame: Literal["tcp", "base"] = param("tcp", doc="frame the offset is expressed in")
    speed_mps: SpeedMps = param(0.05, doc="TCP speed")
    accel_mps2: AccelMps2 = param(0.5, doc="TCP acceleration")
    stop_on_force_n: ForceN | None = param(None,
                                          doc="end with 'contact' when |F| exceeds this (guarded move)")


class MoveRelative(MotionSkill):
    """Straight-line move by an offset in the TCP or base frame; optionally guarded: ends
    'contact' when the force passes ``stop_on_force_n``."""

    name = "move_relative"
    Params = MoveRelativeParams
    outcomes: ClassVar[tuple[str, ...]] = ("succeeded", "contact")

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        return {"offset_m": [0.0, 0.0, 0.02], "speed_mps": 0.05}, {}

    @classmethod
    def guarded_motions(cls, params: BaseModel) -> list[GuardedMotion]:
        assert isinstance(params, MoveRelativeParams)
        if params.stop_on_force_n is None:
            return []
        return [GuardedMotion(params.speed_mps, params.stop_on_force_n, "hardware", "speed_mps")]

    def start(self, ctx: SkillContext) -> None:
        p = self.params
        target = ctx.robot.state().tcp2base.copy()
        offset = np.asarray(p.offset_m, float)
        target[:3, 3] += target[:3, :3] @ offset if p.frame == "tcp" else offset
        ctx.robot.move_linear(target, p.speed_mps, p.accel_mps2, stop_on_force_n=p.stop_on_force_n)
        self._ft = FrozenFtCheck() if p.stop_on_force_n is not None else None

    def tick(self, ctx: SkillContext) -> Status:
        state = ctx.robot.state()
        guard = self.params.stop_on_force_n
        if state.motion is MotionStatus.STOPPED and guard is not None and state.stop_cause is StopCause.FORCE_GUARD:
            # stopped by its force guard (a stop from elsewhere is a failure)
            return Done("contact", f"|F| = {force_norm(state):.1f} N passed {guard:g} N ({state.stop_reason})")
        frozen = self._ft.update(state) if self._ft is not None else None
        if frozen:  # the guard trusts a stale reading: stop rather than press on blind
            ctx.robot.stop()
            return Done(FAILED, frozen)
        done = motion_done(state, self.name)
        if done is not None and done.outcome == FAILED:
            return done
        return done or RUNNING
