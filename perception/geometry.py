"""Rigid-transform helpers: 4x4 homogeneous matrices in metres, rotation vectors in radians.

Names follow ``<to>_from_<from>`` for conversions and ``a2b`` for transforms (``tag2camera``
takes tag coordinates to camera coordinates).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from perception.errors import InvalidInput

FloatArray = NDArray[np.float64]


def matrix_from_rotvec_translation(rotvec_rad: ArrayLike, translation_m: ArrayLike) -> FloatArray:
    """Build a 4x4 transform from a rotation vector (rad, shape (3,)) and a translation (m)."""
    rotvec = np.asarray(rotvec_rad, dtype=np.float64).reshape(3)
    translation = np.asarray(translation_m, dtype=np.float64).reshape(3)
    transform = np.eye(4)
    transform[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    transform[:3, 3] = translation
    return transform


def rotvec_translation_from_matrix(transform: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Split a 4x4 transform into (rotation vector rad (3,), translation m (3,))."""
    matrix = as_transform(transform)
    return Rotation.from_matrix(matrix[:3, :3]).as_rotvec(), matrix[:3, 3].copy()


def matrix_from_rotation_translation(rotation: ArrayLike, translation_m: ArrayLike) -> FloatArray:
    """Build a 4x4 transform from a 3x3 rotation matrix and a translation (m, shape (3,))."""
    transform = np.eye(4)
    transform[:3, :3] = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
    transform[:3, 3] = np.asarray(translation_m, dtype=np.float64).reshape(3)
    return transform


def invert_transform(transform: ArrayLike) -> FloatArray:
    """Inverse of a rigid 4x4 transform (``a2b`` -> ``b2a``) without a general inverse."""
    matrix = np.asarray(transform, dtype=np.float64)
    inverse = np.eye(4)
    rotation_t = matrix[:3, :3].T
    inverse[:3, :3] = rotation_t
    inverse[:3, 3] = -rotation_t @ matrix[:3, 3]
    return inverse


def as_transform(value: ArrayLike, name: str = "transform", tol: float = 1e-6) -> FloatArray:
    """Validate and return a rigid 4x4 transform (float64 copy).

    Raises:
        InvalidInput: wrong shape, non-finite values, a bottom row other than (0, 0, 0, 1),
            or a rotation block that is not orthonormal with determinant +1 (within ``tol``).
    """
    matrix = np.array(value, dtype=np.float64)
    if matrix.shape != (4, 4):
        raise InvalidInput(f"{name}: expected a 4x4 matrix, got shape {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise InvalidInput(f"{name}: contains non-finite values")
    if not np.allclose(matrix[3], [0.0, 0.0, 0.0, 1.0], atol=tol):
        raise InvalidInput(f"{name}: bottom row must be [0, 0, 0, 1], got {matrix[3].tolist()}")
    rotation = matrix[:3, :3]
    orthonormality = float(np.abs(rotation.T @ rotation - np.eye(3)).max())
    if orthonormality > 1e3 * tol or abs(np.linalg.det(rotation) - 1.0) > 1e3 * tol:
        raise InvalidInput(
            f"{name}: rotation block is not a proper rotation "
            f"(|R^T R - I| = {orthonormality:.2e}, det = {np.linalg.det(rotation):.6f})"
        )
    return matrix


def rotation_angle_deg(rotation: ArrayLike) -> float:
    """Angle of a 3x3 rotation matrix (degrees, in [0, 180])."""
    matrix = np.asarray(rotation, dtype=np.float64)
    cos_angle = np.clip((np.trace(matrix) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.degrees(np.arccos(cos_angle)))


def pose_error(estimate: ArrayLike, truth: ArrayLike) -> tuple[float, float]:
    """Distance between two poses of the same frame pair.

    Returns:
        (translation error in m, rotation error in degrees): ``|t_est - t_true|`` and the angle
        of ``R_est^T R_true``.
    """
    estimate_m = np.asarray(estimate, dtype=np.float64)
    truth_m = np.asarray(truth, dtype=np.float64)
    translation_error_m = float(np.linalg.norm(estimate_m[:3, 3] - truth_m[:3, 3]))
    rotation_error_deg = rotation_angle_deg(estimate_m[:3, :3].T @ truth_m[:3, :3])
    return translation_error_m, rotation_error_deg


def transform_points(transform: ArrayLike, points: ArrayLike) -> FloatArray:
    """Apply a 4x4 transform to points of shape (N, 3); returns shape (N, 3)."""
    matrix = np.asarray(transform, dtype=np.float64)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return pts @ matrix[:3, :3].T + matrix[:3, 3]


def mean_rotation(rotations: ArrayLike) -> FloatArray:
    """Chordal L2 mean of rotation matrices of shape (N, 3, 3); returns a 3x3 rotation."""
    return Rotation.from_matrix(np.asarray(rotations, dtype=np.float64)).mean().as_matrix()
