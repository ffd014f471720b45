"""``spiral_search``: press along the tool axis and sweep an Archimedean spiral until the tool
drops into a hole.

Frames: the spiral lies in the TCP's x-y plane at start; the push is along the TCP z axis.
Velocity control: each tick sends a Cartesian velocity (``move_velocity``, base frame).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel

from executive import telemetry as tm
from executive.params import ForceN, SpeedMps, param
from executive.skill import RUNNING, Done, GuardedMotion, Skill, SkillContext, SkillParams, Status


class SpiralParams(SkillParams):
    push_force_n: ForceN = param(5.0, doc="contact force held along the tool axis")
    admittance_mpsn: float = param(0.002, unit="m/s/N", gt=0, le=0.05, doc="axial speed per N of force error")
    pitch_m: float = param(0.001, unit="m", gt=0, le=0.01, doc="distance between spiral turns")
    speed_mps: SpeedMps = param(0.005, doc="speed along the spiral")
    max_radius_m: float = param(0.004, unit="m", gt=0, le=0.05, doc="give up beyond this radius")
    drop_m: float = param(0.002, unit="m", gt=0, le=0.05, doc="advance along the axis that means 'in the hole'")


class SpiralSearch(Skill[SpiralParams]):
    """Press along the tool axis and sweep a spiral until the tool drops into a hole ('found')
    or the spiral reaches max_radius_m ('not_found')."""

    name = "spiral_search"
    Params = SpiralParams
    outcomes = ("found", "not_found")
    failures = ("not_found",)

    @classmethod
    def guarded_motions(cls, params: BaseModel) -> list[GuardedMotion]:
        # the axial approach (admittance x force error) is watched in tick
        assert isinstance(params, SpiralParams)
        return [GuardedMotion(params.admittance_mpsn * params.push_force_n, params.push_force_n, "tick",
                              "admittance_mpsn")]

    def start(self, ctx: SkillContext) -> None:
        self._start = ctx.robot.state().tcp2base.copy()
        self._theta = 0.0
        self._t_prev = ctx.now_s()

    def tick(self, ctx: SkillContext) -> Status:
        p = self.params
        state = ctx.robot.state()
        rot = self._start[:3, :3]
        advance = float((state.tcp2base[:3, 3] - self._start[:3, 3]) @ rot[:, 2])
        if advance >= p.drop_m:
            ctx.robot.stop()
            return Done("found", f"advanced {advance * 1000:.1f} mm at radius "
                                 f"{self._radius() * 1000:.1f} mm")
        if self._radius() > p.max_radius_m:
            ctx.robot.stop()
            return Done("not_found", f"no hole within {p.max_radius_m * 1000:.1f} mm")
        now = ctx.now_s()
        dt, self._t_prev = now - self._t_prev, now
        r = max(self._radius(), p.pitch_m / 4)
        self._theta += p.speed_mps * dt / r
        # tangential velocity of r(theta) = b theta, b = pitch / 2 pi
        b = p.pitch_m / (2 * math.pi)
        c, s = math.cos(self._theta), math.sin(self._theta)
        v_xy = np.array([b * c - r * s, b * s + r * c])
        v_xy *= p.speed_mps / max(float(np.linalg.norm(v_xy)), 1e-9)
        push_error_n = p.push_force_n + float(state.wrench_tcp[2])  # contact force is -Fz
        v_tcp = np.array([v_xy[0], v_xy[1], p.admittance_mpsn * push_error_n])
        twist = np.zeros(6)
        twist[:3] = rot @ v_tcp
        ctx.robot.move_velocity(twist, accel_mps2=0.5)
        ctx.publish(tm.Scalars("plots/spiral/search", [r * 1000, -float(state.wrench_tcp[2])],
                               ("radius mm", "push N")))
        return RUNNING

    def stop(self, ctx: SkillContext) -> None:
        ctx.robot.stop()

    def _radius(self) -> float:
        return self.params.pitch_m * self._theta / (2 * math.pi)
