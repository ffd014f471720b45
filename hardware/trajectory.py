"""Deterministic motion generators shared by every backend (pure functions of time).

- :class:`Trapezoid`: 1-D trapezoidal (or triangular) profile over a distance.
- :class:`Brake`: 1-D constant deceleration from a speed to standstill.
- :class:`LinearPath`: straight TCP line + slerp orientation, parameterised by ``u in [0, 1]``.
- :class:`JointPath`: straight line in joint space.
- :class:`TwistRamp`: Cartesian velocity ramping toward a target twist at a bounded rate.

Every ``sample(t_s)`` is closed-form, so the same call sequence gives bit-identical results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from hardware.transforms import FloatArray


@dataclass(frozen=True)
class Trapezoid:
    """Trapezoidal speed profile covering ``distance`` (>= 0) from rest to rest.

    Units are those of ``distance`` (m or rad) per second; ``speed`` and ``accel`` > 0.
    """

    distance: float
    speed: float
    accel: float

    @property
    def _peak(self) -> float:
        return min(self.speed, math.sqrt(self.distance * self.accel))

    @property
    def peak_speed(self) -> float:
        """Highest speed the profile reaches (distance units per second)."""
        return self._peak

    @property
    def duration_s(self) -> float:
        """Total time, s."""
        if self.distance <= 0.0:
            return 0.0
        v = self._peak
        return v / self.accel * 2.0 + (self.distance - v * v / self.accel) / v

    def sample(self, t_s: float) -> tuple[float, float]:
        """Position and speed at time ``t_s`` (clamped to [0, duration])."""
        if self.distance <= 0.0 or t_s <= 0.0:
            return 0.0, 0.0
        v, a = self._peak, self.accel
        t_acc = v / a
        total = self.duration_s
        if t_s >= total:
            return self.distance, 0.0
        if t_s < t_acc:
            return 0.5 * a * t_s * t_s, a * t_s
        t_dec = total - t_acc
        if t_s < t_dec:
            return 0.5 * a * t_acc * t_acc + v * (t_s - t_acc), v
        rest = total - t_s
        return self.distance - 0.5 * a * rest * rest, a * rest


@dataclass(frozen=True)
class Brake:
    """Constant deceleration ``decel`` (> 0) from position ``pos0`` moving at ``speed0`` (>= 0)."""

    pos0: float
    speed0: float
    decel: float

    @property
    def duration_s(self) -> float:
        """Time to standstill, s."""
        return self.speed0 / self.decel

    def sample(self, t_s: float) -> tuple[float, float]:
        """Position and speed at ``t_s`` after the start of braking."""
        t = min(max(t_s, 0.0), self.duration_s)
        return self.pos0 + self.speed0 * t - 0.5 * self.decel * t * t, self.speed0 - self.decel * t


class LinearPath:
    """Straight line from ``start`` to ``goal`` (both TCP poses (4, 4) in ``base``), the
    orientation slerped with the same path parameter ``u in [0, 1]``.

    ``length`` is the 1-D distance a profile runs over: metres of translation, or the
    rotation angle scaled by ``speed / angular_speed`` when rotation dominates, so one
    profile respects both the linear and the angular speed limits.
    """

    def __init__(self, start: FloatArray, goal: FloatArray, lin_per_rad_m: float) -> None:
        self.start = np.asarray(start, float).copy()
        self.goal = np.asarray(goal, float).copy()
        self.delta_m = self.goal[:3, 3] - self.start[:3, 3]
        rel = self.start[:3, :3].T @ self.goal[:3, :3]
        # slerp: R(u) = R0 exp(u w_local), w_local = log(R0^T R1), the shortest rotation
        self._w_local = Rotation.from_matrix(rel).as_rotvec()
        self._w_base = self.start[:3, :3] @ self._w_local
        self.angle_rad = float(np.linalg.norm(self._w_local))
        self.length = max(float(np.linalg.norm(self.delta_m)), self.angle_rad * lin_per_rad_m)

    def pose(self, u: float) -> FloatArray:
        """Pose (4, 4) at path parameter ``u`` (clamped to [0, 1])."""
        u = min(max(u, 0.0), 1.0)
        out = np.eye(4)
        out[:3, :3] = self.start[:3, :3] @ pin.exp3(u * self._w_local)
        out[:3, 3] = self.start[:3, 3] + u * self.delta_m
        if u == 1.0:
            out[:3, :3] = self.goal[:3, :3]
        return out

    def twist(self, u_rate: float) -> FloatArray:
        """TCP twist ``[v, w]`` (6,) in ``base`` for a path-parameter rate ``du/dt`` (1/s)."""
        return np.concatenate([self.delta_m * u_rate, self._w_base * u_rate])


class JointPath:
    """Straight line in joint space from ``q0`` to ``q1`` (rad, shape (6,)); its length is the
    largest joint distance, so a profile on it bounds every joint's speed."""

    def __init__(self, q0: FloatArray, q1: FloatArray) -> None:
        self.q0 = np.asarray(q0, float).copy()
        self.q1 = np.asarray(q1, float).copy()
        self.length = float(np.max(np.abs(self.q1 - self.q0)))

    def q(self, u: float) -> FloatArray:
        """Joint angles (6,) at ``u`` (clamped to [0, 1])."""
        u = min(max(u, 0.0), 1.0)
        return self.q0 + u * (self.q1 - self.q0)


@dataclass(frozen=True)
class TwistRamp:
    """Velocity that ramps linearly from ``twist0`` to ``twist1`` (both (6,), m/s and rad/s) so
    the linear part changes at ``accel_mps2`` (the angular part at the same relative rate)."""

    twist0: FloatArray
    twist1: FloatArray
    accel_mps2: float
    angular_accel_radps2: float

    @property
    def duration_s(self) -> float:
        """Time to reach ``twist1``, s."""
        d = np.asarray(self.twist1) - np.asarray(self.twist0)
        return max(
            float(np.linalg.norm(d[:3])) / self.accel_mps2,
            float(np.linalg.norm(d[3:])) / self.angular_accel_radps2,
        )

    def sample(self, t_s: float) -> FloatArray:
        """Twist (6,) at ``t_s`` after the command."""
        total = self.duration_s
        if total <= 0.0 or t_s >= total:
            return np.asarray(self.twist1, float).copy()
        f = max(t_s, 0.0) / total
        return (1.0 - f) * np.asarray(self.twist0, float) + f * np.asarray(self.twist1, float)


def integrate_twist(pose: FloatArray, twist_base: FloatArray, dt_s: float) -> FloatArray:
    """Move a pose (4, 4) by a constant twist ``[v, w]`` (6,) in ``base`` during ``dt_s``:
    position ``+= v dt``, orientation ``= exp(w dt) R`` (rotation about the TCP origin)."""
    out = np.asarray(pose, float).copy()
    out[:3, 3] += np.asarray(twist_base[:3]) * dt_s
    w = np.asarray(twist_base[3:]) * dt_s
    if np.any(w):
        out[:3, :3] = Rotation.from_rotvec(w).as_matrix() @ out[:3, :3]
    return out
