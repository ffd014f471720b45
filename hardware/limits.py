"""Safety checks shared by every backend (mock, PyBullet cell, real driver).

Each ``check_*`` function raises :class:`~hardware.errors.LimitViolation` with a message that
says what was expected and what came; :func:`wrench_violation` returns such a message (or None)
so a backend can latch a protective stop at its own rate without raising in its loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from hardware.errors import LimitViolation
from hardware.interface import SafetyLimits
from hardware.transforms import FloatArray

_AXES = "xyz"


def workspace_violation(
    limits: SafetyLimits, pos_m: FloatArray | Sequence[float], what: str = "target"
) -> str | None:
    """Message when ``pos_m`` (3,) in ``base`` lies outside the workspace box, else None."""
    lo, hi = limits.workspace_min_m, limits.workspace_max_m
    for i, axis in enumerate(_AXES):
        if not lo[i] <= pos_m[i] <= hi[i]:
            return (
                f"{what} {axis}={pos_m[i]:.3f} m is outside the workspace box "
                f"{axis} in [{lo[i]:.3f}, {hi[i]:.3f}] m"
            )
    return None


def check_workspace(limits: SafetyLimits, pos_m: FloatArray, what: str = "target") -> None:
    """Raise LimitViolation when the TCP position (3,) in ``base`` leaves the workspace box."""
    msg = workspace_violation(limits, np.asarray(pos_m, float), what)
    if msg:
        raise LimitViolation(msg)


def _check_positive(name: str, value: float, unit: str) -> None:
    if not np.isfinite(value) or value <= 0.0:
        raise LimitViolation(f"{name} must be a finite number > 0 {unit}, got {value!r}")


def _check_max(what: str, value: float, limits: SafetyLimits, field: str, unit: str) -> None:
    """Raise when ``value`` exceeds the limit ``limits.<field>`` (same unit)."""
    limit = getattr(limits, field)
    if value > limit:
        raise LimitViolation(f"{what} {value:.3f} {unit} exceeds the limit {field}={limit:.3f} {unit}")


def check_tcp_speed(limits: SafetyLimits, speed_mps: float, accel_mps2: float) -> None:
    """Raise when a Cartesian move's speed (m/s) or acceleration (m/s^2) is not in
    ``(0, limit]``."""
    _check_positive("speed_mps", speed_mps, "m/s")
    _check_positive("accel_mps2", accel_mps2, "m/s^2")
    _check_max("TCP speed", speed_mps, limits, "max_tcp_speed_mps", "m/s")
    _check_max("TCP acceleration", accel_mps2, limits, "max_tcp_accel_mps2", "m/s^2")


def check_twist(limits: SafetyLimits, twist_base: FloatArray, accel_mps2: float) -> None:
    """Raise when a velocity command ``[v, w]`` (6,) exceeds the TCP speed limits."""
    twist = np.asarray(twist_base, float)
    if twist.shape != (6,) or not np.all(np.isfinite(twist)):
        raise LimitViolation(
            f"twist_base must be 6 finite numbers [vx vy vz wx wy wz], got {twist}"
        )
    _check_positive("accel_mps2", accel_mps2, "m/s^2")
    _check_max("TCP speed |v|", float(np.linalg.norm(twist[:3])), limits, "max_tcp_speed_mps", "m/s")
    _check_max("TCP angular speed |w|", float(np.linalg.norm(twist[3:])), limits,
               "max_tcp_angular_speed_radps", "rad/s")
    _check_max("TCP acceleration", accel_mps2, limits, "max_tcp_accel_mps2", "m/s^2")


def check_joint_speed(limits: SafetyLimits, speed_radps: float, accel_radps2: float) -> None:
    """Raise when a joint move's speed (rad/s) exceeds the limit or either value is not > 0."""
    _check_positive("speed_radps", speed_radps, "rad/s")
    _check_positive("accel_radps2", accel_radps2, "rad/s^2")
    _check_max("joint speed", speed_radps, limits, "max_joint_speed_radps", "rad/s")


def joint_rates_violation(limits: SafetyLimits, qd_radps: ArrayLike, where: str) -> str | None:
    """Message when any joint rate (6,) exceeds ``max_joint_speed_radps``, else None."""
    qd_radps = np.asarray(qd_radps, dtype=np.float64)
    worst = int(np.argmax(np.abs(qd_radps)))
    if abs(qd_radps[worst]) > limits.max_joint_speed_radps:
        return (
            f"{where} needs joint {worst + 1} at {abs(qd_radps[worst]):.3f} rad/s, above the "
            f"limit max_joint_speed_radps={limits.max_joint_speed_radps:.3f} rad/s "
            "(slow the move down or keep away from singularities)"
        )
    return None


def check_joint_target(q_rad: FloatArray, q_min_rad: FloatArray, q_max_rad: FloatArray) -> None:
    """Raise when a joint target (6,) is not finite or outside the joint range (rad)."""
    q = np.asarray(q_rad, float)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise LimitViolation(f"q_rad must be 6 finite joint angles in rad, got {q}")
    for i in range(6):
        if not q_min_rad[i] <= q[i] <= q_max_rad[i]:
            raise LimitViolation(
                f"joint {i + 1} target {q[i]:.3f} rad is outside its range "
                f"[{q_min_rad[i]:.3f}, {q_max_rad[i]:.3f}] rad"
            )


def check_pose_matrix(pose: FloatArray, name: str = "tcp2base") -> FloatArray:
    """Return ``pose`` as a float (4, 4) array; raise when it is not a rigid transform."""
    arr = np.asarray(pose, float)
    if arr.shape != (4, 4) or not np.all(np.isfinite(arr)):
        raise LimitViolation(f"{name} must be a finite 4x4 matrix, got shape {arr.shape}")
    rot = arr[:3, :3]
    ortho_err = float(np.abs(rot.T @ rot - np.eye(3)).max())
    if ortho_err > 1e-6 or abs(np.linalg.det(rot) - 1.0) > 1e-6 or np.any(arr[3] != [0, 0, 0, 1]):
        raise LimitViolation(
            f"{name} must be a rigid transform (orthonormal rotation, det 1, last row 0 0 0 1); "
            f"got rotation orthogonality error {ortho_err:.1e}, last row {arr[3].tolist()}"
        )
    return arr


def wrench_violation(limits: SafetyLimits, wrench: FloatArray) -> str | None:
    """Message when |F| or |M| of a measured wrench (6,) exceeds the protective-stop limits.
    (Runs once per controller package on the ur backend: plain floats, no array temporaries.)"""
    fx, fy, fz, mx, my, mz = np.asarray(wrench, dtype=float)[:6].tolist()
    force = math.sqrt(fx * fx + fy * fy + fz * fz)
    torque = math.sqrt(mx * mx + my * my + mz * mz)
    if force > limits.max_force_n:
        return f"measured force |F|={force:.1f} N exceeds max_force_n={limits.max_force_n:.1f} N"
    if torque > limits.max_torque_nm:
        return (
            f"measured torque |M|={torque:.2f} N m exceeds max_torque_nm="
            f"{limits.max_torque_nm:.2f} N m"
        )
    return None
