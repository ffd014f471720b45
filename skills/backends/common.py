"""Pieces every backend adapter shares: limits conversion and robot telemetry."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from executive import telemetry as tm
from executive.mission import LimitsSpec
from hardware.assets import robot_data_share_dir, ur5_urdf_for_pybullet
from hardware.interface import RobotState, SafetyLimits
from hardware.kinematics import JOINT_NAMES, dh_urdf

ROBOT_ENTITY = "world/robot"
MAKE_SAFE_DT_S = 0.008
"""Period at which ``make_safe`` steps a simulated backend, s (the UR5's CB3 controller rate)."""


def safety_limits(spec: LimitsSpec) -> SafetyLimits:
    """The hardware layer's limits from the mission's ``limits`` section."""
    return SafetyLimits(
        max_tcp_speed_mps=spec.max_tcp_speed_mps,
        max_tcp_accel_mps2=spec.max_tcp_accel_mps2,
        max_tcp_angular_speed_radps=spec.max_tcp_angular_speed_radps,
        max_joint_speed_radps=spec.max_joint_speed_radps,
        max_force_n=spec.max_force_n,
        max_torque_nm=spec.max_torque_nm,
        workspace_min_m=spec.workspace_m.min_m,
        workspace_max_m=spec.workspace_m.max_m,
    )


_BASE_LINK2BASE = np.diag([-1.0, -1.0, 1.0, 1.0])


def robot_model_records(limits: SafetyLimits, robot_model: str = "ur5") -> list[tm.Record]:
    """Static records: the arm's URDF (the UR5's meshes; other models their DH chain) and the
    workspace box."""
    lo, hi = np.asarray(limits.workspace_min_m), np.asarray(limits.workspace_max_m)
    box2world = np.eye(4)
    box2world[:3, 3] = (lo + hi) / 2
    return [
        # the UR5 URDF's root (base_link) is the controller's base turned 180 deg about z; the
        # DH chain's root is the controller's base itself. Poses are logged in base.
        tm.RobotModel(ROBOT_ENTITY, str(ur5_urdf_for_pybullet()), str(robot_data_share_dir()), _BASE_LINK2BASE)
        if robot_model == "ur5" else tm.RobotModel(ROBOT_ENTITY, str(dh_urdf(robot_model))),
        tm.Box3D("world/workspace", tuple((hi - lo) / 2), box2world, color_rgb=(60, 60, 70)),
    ]


VIEW_HZ = 25.0
"""Most pose and ground-truth records per second of sim time (the 3D view; the wrench keeps
every tick)."""


class RobotTelemetry:
    """Per-tick records of a robot: wrench every tick; joints and TCP every ``every`` ticks."""

    MAX_PATH_POINTS = 2000
    PATH_STEP_M = 0.0005

    def __init__(self, every: int = 5, path_every: int = 25) -> None:
        self.every = self._every_setting = max(1, every)
        self.path_every = self._path_setting = max(self.every, path_every)
        self._path: list[tuple[float, float, float]] = []
        self._dt_s = 0.0

    def set_period(self, dt_s: float) -> int:
        """Scale the pose cadence to the control period ``dt_s`` (s): poses at most
        :data:`VIEW_HZ` per second of sim time however fast the loop runs (at 125 Hz the
        settings as given; at 500 Hz four times fewer ticks carry a pose). Returns ``every``."""
        if dt_s != self._dt_s and dt_s > 0:
            self._dt_s = dt_s
            scale = max(1, round(1.0 / (dt_s * VIEW_HZ * self._every_setting)))
            self.every = self._every_setting * scale
            self.path_every = self._path_setting * scale
        return self.every

    def records(self, tick: int, state: RobotState) -> Sequence[tm.Record]:
        w = state.wrench_tcp
        out: list[tm.Record] = [
            tm.Scalars("plots/force_n", w[:3], ("Fx N", "Fy N", "Fz N")),
            tm.Scalars("plots/torque_nm", w[3:], ("Mx N·m", "My N·m", "Mz N·m")),
        ]
        if tick % self.every == 0:
            out.append(tm.JointAngles(ROBOT_ENTITY, dict(zip(JOINT_NAMES, map(float, state.q_rad), strict=True))))
            out.append(tm.Transform("world/tcp", state.tcp2base, axis_length_m=0.05))
            self._extend_path(state.tcp2base[:3, 3])
            if tick % self.path_every == 0 and len(self._path) > 1:
                out.append(tm.LineStrip3D("world/tcp_path", np.array(self._path), color_rgb=(255, 200, 0)))
        return out

    def _extend_path(self, point: np.ndarray) -> None:
        """Keep the TCP path bounded: a point only when the TCP moved ``PATH_STEP_M``, and
        every other point dropped when it reaches ``MAX_PATH_POINTS`` (the cost per record
        stays bounded however long the run)."""
        p = (float(point[0]), float(point[1]), float(point[2]))
        if self._path and sum((a - b) ** 2 for a, b in zip(p, self._path[-1], strict=True)) < self.PATH_STEP_M ** 2:
            return
        self._path.append(p)
        if len(self._path) >= self.MAX_PATH_POINTS:
            self._path = self._path[::2]
