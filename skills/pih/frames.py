"""Pose and wrench helpers of the peg-in-hole skills.

Frames: ``hole`` (origin at the centre of the hole's opening, z into the hole), ``tcp`` (the
peg tip, z along the peg out of the tip), ``base``. A TCP aligned for insertion at depth d is
``hole2base @ translation(0, 0, d)``. Rotation vectors in rad, quaternions ``q_xyzw``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


def pose_from_vec(position_m: FloatArray, q_xyzw: FloatArray) -> FloatArray:
    """Pose (4, 4) from a position (3,) and a quaternion (4,)."""
    out = np.eye(4)
    out[:3, :3] = Rotation.from_quat(q_xyzw).as_matrix()
    out[:3, 3] = position_m
    return out


def rotvec_between(r_from: FloatArray, r_to: FloatArray) -> FloatArray:
    """Rotation vector (3,) of ``r_to @ r_from.T`` (expressed in the common frame), rad."""
    return Rotation.from_matrix(np.asarray(r_to) @ np.asarray(r_from).T).as_rotvec()


def apply_offset(pose: FloatArray, offset: FloatArray) -> FloatArray:
    """``pose`` (4, 4) moved by ``offset`` = (dx, dy, dz, rx, ry, rz) given in the pose's parent
    frame: translated by (dx, dy, dz), turned by the rotation vector about its own origin."""
    out = np.asarray(pose, float).copy()
    out[:3, 3] += offset[:3]
    if np.any(offset[3:]):
        out[:3, :3] = Rotation.from_rotvec(offset[3:]).as_matrix() @ out[:3, :3]
    return out


def wrench_in(wrench_tcp: FloatArray, tcp2frame_rot: FloatArray) -> FloatArray:
    """A wrench (6,) given in the TCP frame, expressed in another frame (same reference point,
    the TCP) by the rotation ``tcp2frame_rot`` (3, 3)."""
    w = np.asarray(wrench_tcp, float)
    return np.concatenate([tcp2frame_rot @ w[:3], tcp2frame_rot @ w[3:]])
