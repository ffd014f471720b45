"""Rigid-transform helpers (4x4 homogeneous matrices, metres, radians).

Naming: ``a2b`` takes coordinates in frame *a* to frame *b*. Quaternions are named by their
order: ``q_xyzw`` (PyBullet, SciPy, Rerun). Rotation conversions go through
:class:`scipy.spatial.transform.Rotation`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


def pose_from_pos_rotmat(pos_m: Sequence[float] | FloatArray, rotmat: FloatArray) -> FloatArray:
    """Pose, shape (4, 4), from a position (3,) in metres and a rotation matrix (3, 3)."""
    pose = np.eye(4)
    pose[:3, :3] = rotmat
    pose[:3, 3] = pos_m
    return pose


def pose_from_pos_quat(pos_m: Sequence[float], q_xyzw: Sequence[float]) -> FloatArray:
    """Pose, shape (4, 4), from a position (3,) in metres and a quaternion ``q_xyzw``."""
    return pose_from_pos_rotmat(pos_m, Rotation.from_quat(q_xyzw).as_matrix())


def pose_from_pos_rpy(pos_m: ArrayLike, rpy_rad: ArrayLike) -> FloatArray:
    """Pose from a position (metres) and fixed-axis roll, pitch, yaw (rad, URDF convention:
    ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``)."""
    return pose_from_pos_rotmat(np.asarray(pos_m, dtype=np.float64), Rotation.from_euler("xyz", rpy_rad).as_matrix())


def pose_from_pos_rotvec(pos_m: Sequence[float], rotvec_rad: Sequence[float]) -> FloatArray:
    """Pose from a position (metres) and a rotation vector (axis * angle, rad)."""
    return pose_from_pos_rotmat(pos_m, Rotation.from_rotvec(rotvec_rad).as_matrix())


def pos_quat_from_pose(pose: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Split a pose (4, 4) into position (3,) metres and quaternion ``q_xyzw`` (4,)."""
    return pose[:3, 3].copy(), Rotation.from_matrix(pose[:3, :3]).as_quat()


def rpy_from_rotmat(rotmat: FloatArray) -> FloatArray:
    """URDF roll, pitch, yaw (rad), shape (3,), of a rotation matrix."""
    return Rotation.from_matrix(rotmat).as_euler("xyz")


def invert(pose: FloatArray) -> FloatArray:
    """Inverse of a rigid transform, shape (4, 4): ``a2b -> b2a``."""
    inv = np.eye(4)
    rot_t = pose[:3, :3].T
    inv[:3, :3] = rot_t
    inv[:3, 3] = -rot_t @ pose[:3, 3]
    return inv


def translation(x_m: float = 0.0, y_m: float = 0.0, z_m: float = 0.0) -> FloatArray:
    """Pure translation, shape (4, 4), metres."""
    pose = np.eye(4)
    pose[:3, 3] = (x_m, y_m, z_m)
    return pose


def rotation_angle_rad(rot_a: FloatArray, rot_b: FloatArray) -> float:
    """Angle (rad) of the relative rotation between two rotation matrices (3, 3)."""
    return float(Rotation.from_matrix(rot_a.T @ rot_b).magnitude())


def pose_error(a2b: FloatArray, c2b: FloatArray) -> tuple[float, float]:
    """Distance between two poses: (translation error in metres, rotation error in rad)."""
    return (
        float(np.linalg.norm(a2b[:3, 3] - c2b[:3, 3])),
        rotation_angle_rad(a2b[:3, :3], c2b[:3, :3]),
    )


def skew(v: FloatArray) -> FloatArray:
    """Cross-product matrix of a 3-vector: ``skew(a) @ b == cross(a, b)``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
