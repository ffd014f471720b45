"""UR pose vectors ``[x, y, z, rx, ry, rz]`` (metres, rotation vector in rad) <-> 4x4 poses."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from hardware.transforms import FloatArray


def pose_vector(pose: FloatArray) -> list[float]:
    """A 4x4 pose as UR's ``[x, y, z, rx, ry, rz]``."""
    rot = np.ascontiguousarray(np.asarray(pose, float)[:3, :3])
    return [*map(float, np.asarray(pose)[:3, 3]), *map(float, pin.log3(rot))]


def pose_matrix(vec: Sequence[float] | FloatArray) -> FloatArray:
    """UR's ``[x, y, z, rx, ry, rz]`` as a 4x4 pose."""
    v = np.asarray(vec, float)
    out = np.empty((4, 4))
    out[:3, :3] = pin.exp3(v[3:6])
    out[:3, 3] = v[:3]
    out[3] = (0.0, 0.0, 0.0, 1.0)
    return out
