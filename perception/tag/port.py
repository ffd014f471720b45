"""From a tag pose in the camera to the tag, port and cover tilt in the robot base frame.

Chain (eye-in-hand): ``tag2base = flange2base @ camera2flange @ tag2camera``; the port (the
socket behind the cover) is ``port2base = tag2base @ port2tag`` where ``port2tag`` is the fixed
pose of the port frame in the tag frame (4x4, metres) that the caller gives (missions carry it).
``port2tag`` is measured with the cover closed: once the cover swings open the tag moves, so
the port pose must be computed from a detection made before opening.

Cover tilt: the tag lies flat on the cover, its z axis pointing into the cover, so the
cover's outward normal is ``n = -z_tag``. The tilt is the angle between ``n`` and a reference
normal ``r`` (the outward normal the cover would have untilted, e.g. the nominal port axis
reversed), both expressed in the same frame: ``tilt = acos(n . r)`` in [0, 180] degrees, with the
rotation axis ``r x n / |r x n|``. :meth:`CoverTilt.about` gives the signed component about a
chosen axis (for example the horizontal axis of a cover hinged along the car's side).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.errors import InvalidInput
from perception.geometry import as_transform

FloatArray = NDArray[np.float64]


def _unit(vector: ArrayLike, name: str) -> FloatArray:
    array = np.asarray(vector, dtype=np.float64).reshape(-1)
    norm = float(np.linalg.norm(array)) if array.size == 3 else 0.0
    if array.size != 3 or norm < 1e-12 or not np.isfinite(norm):
        raise InvalidInput(f"{name}: expected a non-zero 3-vector, got {np.asarray(vector).tolist()}")
    return array / norm


@dataclass(frozen=True)
class CoverTilt:
    """Tilt of the cover relative to a reference normal (all vectors in one frame, unit length).

    Attributes:
        angle_deg: angle between the measured outward normal and the reference, [0, 180].
        axis: unit rotation axis taking the reference to the measured normal (zeros when the
            angle is below 1e-9 rad).
        normal: measured outward normal ``-z_tag``.
        reference: the reference normal.
    """

    angle_deg: float
    axis: FloatArray
    normal: FloatArray
    reference: FloatArray

    def about(self, axis: ArrayLike) -> float:
        """Signed tilt (degrees, right-hand rule) about ``axis``: the angle from the reference
        to the normal after projecting both onto the plane perpendicular to ``axis``."""
        unit_axis = _unit(axis, "axis")
        reference = self.reference - unit_axis * (self.reference @ unit_axis)
        normal = self.normal - unit_axis * (self.normal @ unit_axis)
        if np.linalg.norm(reference) < 1e-12 or np.linalg.norm(normal) < 1e-12:
            raise InvalidInput("axis is parallel to the reference or to the normal; the tilt about it is undefined")
        return float(np.degrees(np.arctan2(unit_axis @ np.cross(reference, normal), reference @ normal)))


def cover_tilt(tag2frame: ArrayLike, reference_normal: ArrayLike) -> CoverTilt:
    """Tilt of the tag's cover for a tag pose in some frame and a reference normal in that frame.

    Args:
        tag2frame: 4x4 pose of the tag (e.g. ``tag2base`` or ``tag2camera``), metres.
        reference_normal: the untilted cover's outward normal in the same frame (any length).
            With ``tag2camera`` and ``(0, 0, -1)`` the tilt is the viewing obliqueness.
    """
    pose = as_transform(tag2frame, "tag2frame")
    reference = _unit(reference_normal, "reference_normal")
    normal = -pose[:3, 2]
    cross = np.cross(reference, normal)
    angle = float(np.arctan2(np.linalg.norm(cross), reference @ normal))
    axis = cross / np.linalg.norm(cross) if np.linalg.norm(cross) > 1e-9 else np.zeros(3)
    return CoverTilt(float(np.degrees(angle)), axis, normal, reference)


@dataclass(frozen=True)
class PortEstimate:
    """Tag and port in the robot base frame, 4x4 transforms in metres."""

    tag2base: FloatArray
    port2base: FloatArray


def tag2base_from_camera(tag2camera: ArrayLike, camera2flange: ArrayLike, flange2base: ArrayLike) -> FloatArray:
    """``flange2base @ camera2flange @ tag2camera`` (4x4 each, metres)."""
    return (as_transform(flange2base, "flange2base") @ as_transform(camera2flange, "camera2flange")
            @ as_transform(tag2camera, "tag2camera"))


def locate_port(tag2camera: ArrayLike, camera2flange: ArrayLike, flange2base: ArrayLike,
                port2tag: ArrayLike) -> PortEstimate:
    """Tag and port poses in the base frame from one detection (cover closed).

    Args:
        tag2camera: detected tag pose, 4x4, metres.
        camera2flange: hand-eye calibration result, 4x4, metres.
        flange2base: robot flange pose when the image was taken, 4x4, metres.
        port2tag: fixed pose of the port frame in the tag frame, 4x4, metres.
    """
    tag2base = tag2base_from_camera(tag2camera, camera2flange, flange2base)
    return PortEstimate(tag2base, tag2base @ as_transform(port2tag, "port2tag"))
