"""The part of a :class:`~hardware.interface.Robot` that every backend driven by a
:class:`~hardware.motion.MotionEngine` shares: commands go to the engine (which validates them
against the limits), the F/T tare is an offset on the raw wrench.

Subclasses set ``engine``, ``kinematics``, ``_limits``, ``_intrinsics`` and keep
``_wrench_raw`` (the biased, un-tared wrench in the TCP frame, N and N m) current; they
implement :meth:`state` and :meth:`capture`.
"""

from __future__ import annotations

import numpy as np

from hardware.interface import CameraIntrinsics, Robot, SafetyLimits
from hardware.kinematics import Ur5Kinematics
from hardware.motion import MotionEngine
from hardware.transforms import FloatArray


class EngineRobot(Robot):
    """Robot commands delegated to a motion engine. Non-blocking, like the interface."""

    engine: MotionEngine
    kinematics: Ur5Kinematics
    _limits: SafetyLimits
    _intrinsics: CameraIntrinsics
    _wrench_raw: FloatArray
    _wrench_offset: FloatArray

    @property
    def tcp2flange(self) -> FloatArray:
        return self.kinematics.tcp2flange.copy()

    @property
    def limits(self) -> SafetyLimits:
        return self._limits

    def tared_wrench(self) -> FloatArray:
        """The wrench after the F/T tare, TCP frame, N and N m, shape (6,)."""
        return self._wrench_raw - self._wrench_offset

    def move_linear(self, tcp2base: FloatArray, speed_mps: float, accel_mps2: float,
                    stop_on_force_n: float | None = None) -> None:
        self.engine.move_linear(tcp2base, speed_mps, accel_mps2, stop_on_force_n)

    def move_joints(self, q_rad: FloatArray, speed_radps: float, accel_radps2: float) -> None:
        self.engine.move_joints(q_rad, speed_radps, accel_radps2)

    def move_velocity(self, twist_base: FloatArray, accel_mps2: float,
                      stop_on_force_n: float | None = None) -> None:
        self.engine.move_velocity(twist_base, accel_mps2, stop_on_force_n)

    def stop(self, decel_mps2: float | None = None) -> None:
        self.engine.stop(decel_mps2)

    def zero_ft(self) -> None:
        self._wrench_offset = np.array(self._wrench_raw, dtype=np.float64, copy=True)

    def reset_protective_stop(self) -> None:
        self.engine.reset_protective_stop()

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics
