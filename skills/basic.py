"""Basic skills: wait, hold position, force watchdog."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel

from executive.params import ForceN, TorqueNm, param
from executive.skill import RUNNING, Done, Skill, SkillContext, SkillParams, Status
from skills.common import force_norm, stop_if_moving


class WaitParams(SkillParams):
    duration_s: float = param(1.0, unit="s", ge=0, le=86400, doc="how long to wait")


class Wait(Skill[WaitParams]):
    """Wait for a while (the robot holds still); ends with 'succeeded'."""

    name = "wait"
    Params = WaitParams
    outcomes = ("succeeded",)

    @classmethod
    def min_duration_s(cls, params: BaseModel) -> float:
        assert isinstance(params, WaitParams)
        return params.duration_s

    def start(self, ctx: SkillContext) -> None:
        self._end_s = ctx.now_s() + self.params.duration_s

    def tick(self, ctx: SkillContext) -> Status:
        return Done("succeeded") if ctx.now_s() >= self._end_s else RUNNING


class HoldParams(SkillParams):
    duration_s: float = param(2.0, unit="s", ge=0, le=86400, doc="how long to hold")
    max_force_n: ForceN = param(60.0, doc="|F| that ends the hold")


class Hold(Skill[HoldParams]):
    """Hold the current pose for a period (e.g. while charging), watching the contact force.

    Ends 'succeeded' after ``duration_s``; 'force_limit' if |F| exceeds ``max_force_n``
    (someone pulled on the cable, the car moved)."""

    name = "hold"
    Params = HoldParams
    outcomes = ("succeeded", "force_limit")
    failures = ("force_limit",)

    @classmethod
    def min_duration_s(cls, params: BaseModel) -> float | None:
        assert isinstance(params, HoldParams)
        return None if params.duration_s > 0 else 0.0  # a force_limit may end it sooner

    def start(self, ctx: SkillContext) -> None:
        stop_if_moving(ctx.robot)
        self._end_s = ctx.now_s() + self.params.duration_s

    def tick(self, ctx: SkillContext) -> Status:
        force = force_norm(ctx.robot.state())
        if force > self.params.max_force_n:
            return Done("force_limit", f"|F| = {force:.1f} N > {self.params.max_force_n:g} N")
        return Done("succeeded") if ctx.now_s() >= self._end_s else RUNNING


class WatchdogParams(SkillParams):
    max_force_n: ForceN = param(80.0, doc="|F| limit")
    max_torque_nm: TorqueNm = param(8.0, doc="|M| limit")
    hold_ticks: int = param(2, ge=1, le=1000, doc="consecutive ticks above a limit before tripping")


class ForceWatchdog(Skill[WatchdogParams]):
    """Watch the wrench beside a motion (in a parallel state): ends 'tripped' and stops the
    robot when |F| or |M| stays above its limit for ``hold_ticks`` ticks. Never ends otherwise."""

    name = "force_watchdog"
    Params = WatchdogParams
    outcomes = ("tripped",)
    failures = ("tripped",)

    def start(self, ctx: SkillContext) -> None:
        self._over = 0

    def tick(self, ctx: SkillContext) -> Status:
        p = self.params
        w = ctx.robot.state().wrench_tcp
        force, torque = float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:]))
        if force <= p.max_force_n and torque <= p.max_torque_nm:
            self._over = 0
            return RUNNING
        self._over += 1
        if self._over < p.hold_ticks:
            return RUNNING
        ctx.robot.stop()
        return Done("tripped", f"|F| = {force:.1f} N (limit {p.max_force_n:g} N), "
                               f"|M| = {torque:.2f} N m (limit {p.max_torque_nm:g} N m)")
