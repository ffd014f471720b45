"""A kinematic mock of the robot: perfect tracking of the shared motion engine's setpoint.

No physics: the joints are exactly where the engine puts them. The wrench is zero plus
optional Gaussian noise, or the force of an optional virtual planar wall (a linear spring on
the TCP penetration), so guarded moves and protective stops can be exercised. The camera
returns a uniform gray image with plausible intrinsics. Time advances only in :meth:`step`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hardware import limits as lim
from hardware.engine_robot import EngineRobot
from hardware.interface import (
    CameraFrame,
    CameraIntrinsics,
    MotionStatus,
    RobotState,
    SafetyLimits,
)
from hardware.kinematics import Ur5Kinematics
from hardware.motion import MotionEngine
from hardware.transforms import FloatArray, translation

#: Home posture (same as the cell's): with the 0.23 m plug the TCP is at (0.45, 0.15, 0.50) m
#: in ``base``, z along +x (toward the car), x to the right (-y base), y down.
DEFAULT_HOME_Q_RAD = (3.404, -2.1074, 2.2328, -3.267, -1.8332, 0.0)


@dataclass(frozen=True)
class VirtualWall:
    """A plane the TCP cannot pass without a spring force.

    Attributes:
        point_m: a point of the plane in ``base``, metres, shape (3,).
        normal: unit normal pointing to the free side, shape (3,).
        stiffness_npm: spring rate, N/m.
    """

    point_m: tuple[float, float, float]
    normal: tuple[float, float, float]
    stiffness_npm: float = 20000.0


class MockRobot(EngineRobot):
    """Kinematic robot for unit tests and the executive's ``--backend mock``.

    Args:
        limits: safety limits.
        q0_rad: initial joints, rad, shape (6,).
        tcp2flange: TCP offset, shape (4, 4), metres (default 0.23 m along flange z, the
            cell's plug).
        seed: seed of the wrench noise generator.
        wrench_noise_std: std of the force (N) and torque (N m) noise, added per step.
        wall: optional virtual wall.
        image_size_px: (width, height) of the gray camera image.
    """

    PHYSICS_DT_S = 0.001
    """Substep (s) at which a mock with a wall checks the force guard and the limits."""

    def __init__(
        self,
        limits: SafetyLimits | None = None,
        q0_rad: FloatArray | tuple[float, ...] = DEFAULT_HOME_Q_RAD,
        tcp2flange: FloatArray | None = None,
        seed: int = 0,
        wrench_noise_std: tuple[float, float] = (0.0, 0.0),
        wall: VirtualWall | None = None,
        image_size_px: tuple[int, int] = (640, 480),
    ) -> None:
        self._limits = limits or SafetyLimits()
        self.kinematics = Ur5Kinematics(translation(z_m=0.23) if tcp2flange is None else tcp2flange)
        self.engine = MotionEngine(self.kinematics, self._limits, np.asarray(q0_rad, float))
        self._rng = np.random.default_rng(seed)
        self._noise_std = wrench_noise_std
        self.wall = wall
        self._wrench_raw = np.zeros(6)
        self._wrench_offset = np.zeros(6)
        self._qd = np.zeros(6)
        w, h = image_size_px
        f = 600.0 * w / 640.0  # the cell camera's focal length, scaled
        self._intrinsics = CameraIntrinsics(
            w, h, np.array([[f, 0.0, (w - 1) / 2], [0.0, f, (h - 1) / 2], [0.0, 0.0, 1.0]])
        )
        self._update_wrench()

    # ------------------------------------------------------------------ time
    @property
    def time_s(self) -> float:
        """Mock time, s."""
        return self.engine.time_s

    def step(self, dt_s: float) -> None:
        """Advance time by ``dt_s`` (> 0): move the setpoint, update the wrench, check the
        force guard and the protective-stop limits. With a wall (the only source of force) they
        are checked along the period at the mock's "physics rate" (every ``PHYSICS_DT_S``, on
        the TCP interpolated between the period's ends), whatever the control rate. Blocks for
        ~100 us."""
        if dt_s <= 0:
            raise ValueError(f"expected dt_s > 0 s, got {dt_s!r}")
        engine = self.engine
        q_prev, pos_prev = engine.q_cmd.copy(), engine.tcp_cmd[:3, 3].copy()
        t0 = engine.time_s
        guard = engine.guard_force_n  # the guard of the motion that runs during this period
        engine.advance(t0 + dt_s)
        n = max(1, math.ceil(dt_s / self.PHYSICS_DT_S - 1e-9)) if self.wall is not None else 1
        for k in range(1, n + 1):
            u = k / n
            wrench = self._wall_wrench(pos_prev + u * (engine.tcp_cmd[:3, 3] - pos_prev)) - self._wrench_offset
            msg = lim.wrench_violation(self._limits, wrench)
            force = float(np.linalg.norm(wrench[:3]))
            if msg or (guard is not None and force > guard and engine.status is not MotionStatus.PROTECTIVE_STOP):
                if msg:
                    engine.protective_stop(msg)
                else:
                    assert guard is not None
                    engine.guard_stop(t0 + u * dt_s, force, guard)
                engine.hold_at(q_prev + u * (engine.q_cmd - q_prev))
                break
        self._update_wrench()
        self._qd = (engine.q_cmd - q_prev) / dt_s

    def _wall_wrench(self, pos_m: FloatArray) -> FloatArray:
        """The wall's wrench on the TCP at position ``pos_m`` (base), TCP frame, no noise."""
        wrench = np.zeros(6)
        if self.wall is not None:
            n = np.asarray(self.wall.normal, float)
            depth = float(np.dot(np.asarray(self.wall.point_m) - pos_m, n))
            if depth > 0:
                wrench[:3] = self.engine.tcp_cmd[:3, :3].T @ (self.wall.stiffness_npm * depth * n)
        return wrench

    def _update_wrench(self) -> None:
        wrench = self._wall_wrench(self.engine.tcp_cmd[:3, 3])
        f_std, m_std = self._noise_std
        if f_std > 0 or m_std > 0:
            noise = self._rng.standard_normal(6)
            wrench[:3] += f_std * noise[:3]
            wrench[3:] += m_std * noise[3:]
        self._wrench_raw = wrench

    # ------------------------------------------------------------------ Robot API
    def state(self) -> RobotState:
        e = self.engine
        return RobotState(
            time_s=e.time_s,
            q_rad=e.q_cmd.copy(),
            qd_radps=self._qd.copy(),
            tcp2base=e.tcp_cmd.copy(),
            tcp_twist_base=e.twist_cmd.copy(),
            wrench_tcp=self._wrench_raw - self._wrench_offset,
            motion=e.status,
            protective_stop=e.protective_stop_latched,
            stop_cause=e.stop_cause,
            stop_reason=e.stop_reason or "",
        )

    def capture(self) -> CameraFrame:
        i = self._intrinsics
        image = np.full((i.height_px, i.width_px, 3), 128, dtype=np.uint8)
        return CameraFrame(image_rgb=image, intrinsics=i, time_s=self.engine.time_s)

    @property
    def motion(self) -> MotionStatus:
        """Shortcut for ``state().motion``."""
        return self.engine.status
