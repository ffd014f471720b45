"""``retract``: withdraw along the tool axis to a safe distance; the mission's recovery state."""

from __future__ import annotations

from executive.params import AccelMps2, SpeedMps, param
from executive.skill import RUNNING, Skill, SkillContext, SkillParams, Status
from hardware.interface import MotionStatus
from hardware.transforms import translation
from skills.common import motion_done, stop_if_moving


class RetractParams(SkillParams):
    distance_m: float = param(0.08, unit="m", gt=0, le=0.5, doc="how far to withdraw along the tool axis")
    speed_mps: SpeedMps = param(0.03, doc="TCP speed")
    accel_mps2: AccelMps2 = param(0.3, doc="TCP acceleration")
    reset_wait_s: float = param(0.5, unit="s", ge=0, le=10, doc="wait before clearing a protective stop")


class Retract(Skill[RetractParams]):
    """Withdraw straight back along the tool (socket) axis to a safe distance. Clears a
    protective stop first (after ``reset_wait_s``), so it works as a recovery state."""

    name = "retract"
    Params = RetractParams

    def start(self, ctx: SkillContext) -> None:
        self._t0 = ctx.now_s()
        self._sent = False
        stop_if_moving(ctx.robot)

    def tick(self, ctx: SkillContext) -> Status:
        p = self.params
        state = ctx.robot.state()
        if not self._sent:
            if state.motion is MotionStatus.MOVING:
                return RUNNING  # still braking from what ran before
            if state.protective_stop:
                if ctx.now_s() - self._t0 < p.reset_wait_s:
                    return RUNNING
                ctx.log("warning", "clearing the protective stop to retract")
                ctx.robot.reset_protective_stop()
            target = ctx.robot.state().tcp2base @ translation(z_m=-p.distance_m)
            ctx.robot.move_linear(target, p.speed_mps, p.accel_mps2)
            self._sent = True
            return RUNNING
        done = motion_done(state, self.name)
        return done or RUNNING

    def stop(self, ctx: SkillContext) -> None:
        stop_if_moving(ctx.robot)
