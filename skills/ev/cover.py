"""Opening the cover: approach on the port axis, touch the cover, L-slide it open, check it.

All positions are in the estimated port frame (blackboard ``port2base``): x right, y down, z
into the socket; the TCP keeps the port's orientation. The cover geometry (where its face is,
where to touch, how far to slide) comes from the mission file.
"""

from __future__ import annotations

from enum import Enum
from typing import Literal

import numpy as np
from pydantic import BaseModel

from executive.params import AccelMps2, ForceN, SpeedMps, param
from executive.skill import FAILED, RUNNING, Done, GuardedMotion, Skill, SkillContext, SkillParams, Status
from hardware.interface import MotionStatus, StopCause
from hardware.transforms import translation
from skills.common import FT_FROZEN_S, FrozenFtCheck, force_norm, motion_done, stop_if_moving
from skills.ev.common import in_port, tcp_in_port
from skills.motion import MotionSkill


def _nominal_port() -> np.ndarray:
    """The default cell's port pose, for the contract examples."""
    out = np.eye(4)
    out[:3, :3] = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    out[:3, 3] = (0.72, 0.15, 0.45)
    return out


class ApproachParams(SkillParams):
    point_m: tuple[float, float] = param((0.0, 0.025), unit="m", doc="x, y of the touch point in the port frame")
    cover_face_z_m: float = param(-0.0045, unit="m", ge=-0.1, le=0.0, doc="cover face along the port axis")
    standoff_m: float = param(0.2, unit="m", ge=0.005, le=0.5, doc="distance in front of the cover face")
    speed_mps: SpeedMps = param(0.1, doc="TCP speed")
    accel_mps2: AccelMps2 = param(0.5, doc="TCP acceleration")


class Approach(MotionSkill):
    """Move to the standoff pose on the port axis, in front of the touch point of the cover."""

    name = "approach"
    Params = ApproachParams
    params: ApproachParams
    reads = ("port2base",)

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        return {"standoff_m": 0.15}, {"port2base": _nominal_port()}

    def start(self, ctx: SkillContext) -> None:
        p = self.params
        target = in_port(ctx.blackboard["port2base"], *p.point_m, p.cover_face_z_m - p.standoff_m)
        ctx.robot.move_linear(target, p.speed_mps, p.accel_mps2)


class TouchParams(SkillParams):
    cover_face_z_m: float = param(-0.0045, unit="m", ge=-0.1, le=0.0, doc="expected cover face along the port axis")
    force_threshold_n: ForceN = param(5.0, doc="contact when |F| passes this")
    fast_speed_mps: SpeedMps = param(0.05, doc="speed until slow_zone_m before the face")
    contact_speed_mps: SpeedMps = param(0.02, doc="speed near the face")
    slow_zone_m: float = param(0.01, unit="m", ge=0, le=0.1, doc="slow down this far before the expected face")
    overshoot_m: float = param(0.006, unit="m", gt=0, le=0.05, doc="'no_contact' this far past the expected face")
    compression_m: float = param(0.0004, unit="m", ge=0, le=0.005,
                                 doc="how far the TCP stops past the face at the threshold (mount compliance)")
    correct_depth: bool = param(True, doc="shift port2base along its axis so the face is where it was touched")
    max_correction_m: float = param(0.005, unit="m", gt=0, le=0.05, doc="larger depth errors are 'no_contact'")
    accel_mps2: AccelMps2 = param(0.5, doc="TCP acceleration")
    ft_frozen_s: float = param(FT_FROZEN_S, unit="s", gt=0, le=1.0,
                               doc="'failed' when the F/T reading stays bit-identical this long while moving")


class TouchCover(Skill[TouchParams]):
    """Guarded move along the port axis until the contact force passes the threshold
    ('contact'); 'no_contact' when the expected distance is exceeded; 'failed' when the F/T
    reading is frozen (:class:`skills.common.FrozenFtCheck`). Refines the port depth from where
    the cover was touched."""

    name = "touch_cover"
    Params = TouchParams
    outcomes = ("contact", "no_contact")
    failures = ("no_contact",)
    reads = ("port2base",)
    writes = ("port2base", "cover_contact_m")

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        return {}, {"port2base": _nominal_port()}

    @classmethod
    def guarded_motions(cls, params: BaseModel) -> list[GuardedMotion]:
        assert isinstance(params, TouchParams)
        return [GuardedMotion(params.fast_speed_mps, params.force_threshold_n, "hardware", "fast_speed_mps"),
                GuardedMotion(params.contact_speed_mps, params.force_threshold_n, "hardware", "contact_speed_mps")]

    def start(self, ctx: SkillContext) -> None:
        p = self.params
        self._port = np.asarray(ctx.blackboard["port2base"], float)
        x, y, _ = tcp_in_port(ctx.robot.state(), self._port)
        self._xy = (x, y)
        self._slow_z = p.cover_face_z_m - p.slow_zone_m
        self._phase = "fast"
        self._ft = FrozenFtCheck(p.ft_frozen_s)
        z_now = tcp_in_port(ctx.robot.state(), self._port)[2]
        if z_now >= self._slow_z:
            self._phase = "slow"
            self._send_slow(ctx)
        else:
            ctx.robot.move_linear(in_port(self._port, x, y, self._slow_z), p.fast_speed_mps, p.accel_mps2,
                                  stop_on_force_n=p.force_threshold_n)

    def _send_slow(self, ctx: SkillContext) -> None:
        p = self.params
        end = in_port(self._port, *self._xy, p.cover_face_z_m + p.overshoot_m)
        ctx.robot.move_linear(end, p.contact_speed_mps, p.accel_mps2, stop_on_force_n=p.force_threshold_n)

    def tick(self, ctx: SkillContext) -> Status:
        p = self.params
        state = ctx.robot.state()
        if state.motion is MotionStatus.STOPPED and state.stop_cause is StopCause.FORCE_GUARD:
            return self._contact(ctx, state)  # the force guard stopped it (any other stop fails below)
        frozen = self._ft.update(state)
        if frozen:  # the guard trusts this reading: stop before the overshoot presses on blind
            ctx.robot.stop()
            return Done(FAILED, frozen)
        if state.motion is MotionStatus.DONE:
            if self._phase == "fast":
                self._phase = "slow"
                self._send_slow(ctx)
                return RUNNING
            return Done("no_contact", f"no contact up to {p.overshoot_m * 1000:.1f} mm past the expected face")
        return motion_done(state, self.name) or RUNNING

    def _contact(self, ctx: SkillContext, state) -> Done:
        p = self.params
        z = float(tcp_in_port(state, self._port)[2])
        error = z - (p.cover_face_z_m + p.compression_m)
        if abs(error) > p.max_correction_m:
            return Done("no_contact", f"contact {error * 1000:+.1f} mm from the expected face: not the cover")
        port = self._port @ translation(z_m=error) if p.correct_depth else self._port
        ctx.blackboard["port2base"] = port
        ctx.blackboard["cover_contact_m"] = state.tcp2base[:3, 3].copy()
        return Done("contact", f"|F| = {force_norm(state):.1f} N at {error * 1000:+.2f} mm from the expected face")

    def stop(self, ctx: SkillContext) -> None:
        stop_if_moving(ctx.robot)


class _Phase(Enum):
    PRESS = 1
    SLIDE = 2
    BACK = 3
    PROBE = 4
    CLEAR = 5


class SlideParams(SkillParams):
    cover_face_z_m: float = param(-0.0045, unit="m", ge=-0.1, le=0.0, doc="cover face along the port axis")
    press_m: float = param(0.0004, unit="m", ge=0, le=0.005, doc="extra push after contact, keeps light contact")
    press_speed_mps: SpeedMps = param(0.005, doc="speed of the press")
    slide_m: float = param(0.04, unit="m", gt=0, le=0.2, doc="sideways travel (port x)")
    direction: Literal["right", "left"] = param("right", doc="slide to the right (+x port) or to the left")
    slide_speed_mps: SpeedMps = param(0.02, doc="slide speed")
    back_off_m: float = param(0.05, unit="m", gt=0, le=0.3, doc="retreat along the axis after the slide")
    probe_point_m: tuple[float, float] = param((0.0, -0.02), unit="m",
                                               doc="a point (port x, y) the closed cover hides and the open "
                                                   "one leaves free")
    probe_depth_m: float = param(0.0015, unit="m", gt=0, le=0.004,
                                 doc="probe this far past the closed cover face (stays in front of the housing)")
    probe_force_n: ForceN = param(4.0, doc="contact at the probe means the cover is shut")
    speed_mps: SpeedMps = param(0.05, doc="speed of the other moves")
    slide_accel_mps2: AccelMps2 = param(0.2, doc="acceleration of the press and the slide")
    accel_mps2: AccelMps2 = param(0.5, doc="acceleration of the other moves")


class LSlide(Skill[SlideParams]):
    """Open the cover along the paper's L-shaped path: press lightly, slide sideways, back
    off; then probe where the closed cover would be: free -> 'opened', contact -> 'cover_stuck'."""

    name = "l_slide"
    Params = SlideParams
    outcomes = ("opened", "cover_stuck")
    failures = ("cover_stuck",)
    reads = ("port2base",)

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        return {"slide_m": 0.01, "back_off_m": 0.01}, {"port2base": _nominal_port()}

    @classmethod
    def guarded_motions(cls, params: BaseModel) -> list[GuardedMotion]:
        assert isinstance(params, SlideParams)
        return [GuardedMotion(params.speed_mps, params.probe_force_n, "hardware", "speed_mps")]

    def start(self, ctx: SkillContext) -> None:
        self._port = np.asarray(ctx.blackboard["port2base"], float)
        self._start = tcp_in_port(ctx.robot.state(), self._port)
        self._peak_lateral_n = 0.0
        self._sign = 1.0 if self.params.direction == "right" else -1.0
        self._phase = _Phase.PRESS
        p = self.params
        x, y, z = self._start
        ctx.robot.move_linear(in_port(self._port, x, y, z + p.press_m), p.press_speed_mps, p.slide_accel_mps2)

    def tick(self, ctx: SkillContext) -> Status:
        p = self.params
        state = ctx.robot.state()
        w = state.wrench_tcp
        self._peak_lateral_n = max(self._peak_lateral_n, float(np.hypot(w[0], w[1])))
        if (self._phase is _Phase.PROBE and state.motion is MotionStatus.STOPPED
                and state.stop_cause is StopCause.FORCE_GUARD):
            return self._back_from_probe(ctx, "cover_stuck", f"probe touched the closed cover "
                                                             f"(|F| = {force_norm(state):.1f} N)")
        if state.motion is MotionStatus.MOVING:
            return RUNNING
        done = motion_done(state, f"{self.name} ({self._phase.name.lower()})")
        if done is not None and done.outcome == FAILED:
            return done
        x, y, z = self._start
        if self._phase is _Phase.PRESS:
            self._phase = _Phase.SLIDE
            end = in_port(self._port, x + self._sign * p.slide_m, y, z + p.press_m)
            ctx.robot.move_linear(end, p.slide_speed_mps, p.slide_accel_mps2)
        elif self._phase is _Phase.SLIDE:
            self._phase = _Phase.BACK
            end = in_port(self._port, x + self._sign * p.slide_m, y, p.cover_face_z_m - p.back_off_m)
            ctx.robot.move_linear(end, p.speed_mps, p.accel_mps2)
        elif self._phase is _Phase.BACK:
            self._phase = _Phase.PROBE
            px, py = p.probe_point_m
            ctx.robot.move_linear(in_port(self._port, px, py, p.cover_face_z_m - p.back_off_m), p.speed_mps,
                                  p.accel_mps2)
            self._probe_sent = False
        elif self._phase is _Phase.PROBE:
            if not self._probe_sent:
                self._probe_sent = True
                px, py = p.probe_point_m
                ctx.robot.move_linear(in_port(self._port, px, py, p.cover_face_z_m + p.probe_depth_m), p.speed_mps,
                                      p.accel_mps2, stop_on_force_n=p.probe_force_n)
                return RUNNING
            return self._back_from_probe(ctx, "opened", f"probe found no cover; peak lateral force during the "
                                                        f"slide {self._peak_lateral_n:.1f} N")
        elif self._phase is _Phase.CLEAR:
            return Done(*self._result)
        return RUNNING

    def _back_from_probe(self, ctx: SkillContext, outcome: str, reason: str) -> Status:
        p = self.params
        self._phase = _Phase.CLEAR
        self._result = (outcome, reason)
        px, py = p.probe_point_m
        ctx.robot.move_linear(in_port(self._port, px, py, p.cover_face_z_m - p.back_off_m), p.speed_mps, p.accel_mps2)
        return RUNNING

    def stop(self, ctx: SkillContext) -> None:
        stop_if_moving(ctx.robot)
