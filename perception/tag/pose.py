"""Planar pose from 2D-3D correspondences: EPnP + Levenberg-Marquardt, IPPE as a cross-check.

EPnP alone is unreliable on coplanar points (it occasionally returns a pose that is far off);
both EPnP's and IPPE's solutions are refined with Levenberg-Marquardt on the reprojection
error and the one with the lower error is kept. The angle between the two refined rotations
is reported: near zero in a well-conditioned view, large when the planar two-fold ambiguity
(a nearly fronto-parallel small tag) makes the rotation uncertain.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.geometry import matrix_from_rotation_translation, rotation_angle_deg

FloatArray = NDArray[np.float64]

_LM_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)


@dataclass(frozen=True)
class PlanarPose:
    """Result of :func:`solve_planar_pose`.

    Attributes:
        object2camera: 4x4, metres (object = the frame of ``object_points_m``).
        rms_px: RMS reprojection error over the points, px.
        method: ``"epnp+lm"`` or ``"ippe+lm"`` (the kept solution).
        ippe_disagreement_deg: rotation angle between the two refined solutions, degrees.
    """

    object2camera: FloatArray
    rms_px: float
    method: str
    ippe_disagreement_deg: float


def _rms(object_points: FloatArray, image_points: FloatArray, rvec: FloatArray, tvec: FloatArray,
         camera_matrix: FloatArray, dist_coeffs: FloatArray) -> float:
    projected, _ = cv2.projectPoints(object_points, rvec, tvec, camera_matrix, dist_coeffs)
    return float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - image_points) ** 2, axis=1))))


def _refined(object_points: FloatArray, image_points: FloatArray, rvec: FloatArray, tvec: FloatArray,
             camera_matrix: FloatArray, dist_coeffs: FloatArray) -> tuple[FloatArray, FloatArray, float] | None:
    if not (np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec))):
        return None
    refined_r, refined_t = cv2.solvePnPRefineLM(object_points, image_points, camera_matrix, dist_coeffs,
                                                rvec.copy(), tvec.copy(), _LM_CRITERIA)
    rvec, tvec = np.asarray(refined_r, dtype=np.float64), np.asarray(refined_t, dtype=np.float64)
    rotation, _ = cv2.Rodrigues(rvec)
    depths = (object_points @ rotation.T + tvec.reshape(1, 3))[:, 2]
    if np.any(depths <= 0):
        return None
    return rvec, tvec, _rms(object_points, image_points, rvec, tvec, camera_matrix, dist_coeffs)


def solve_planar_pose(
    object_points_m: FloatArray,
    image_points_px: FloatArray,
    camera_matrix_px: FloatArray,
    dist_coeffs: FloatArray | None = None,
) -> PlanarPose | None:
    """Pose of a planar point set (z = 0 in its own frame) seen by a camera.

    Args:
        object_points_m: shape (N, 3), N >= 4, all with z = 0, metres.
        image_points_px: shape (N, 2), pixels (distorted, matching ``dist_coeffs``).
        camera_matrix_px: K, 3x3.
        dist_coeffs: OpenCV distortion coefficients or None for an ideal camera.

    Returns:
        The best refined pose, or None when neither EPnP nor IPPE gives a pose with the whole
        object in front of the camera.
    """
    obj = np.ascontiguousarray(object_points_m, dtype=np.float64).reshape(-1, 3)
    img = np.ascontiguousarray(image_points_px, dtype=np.float64).reshape(-1, 2)
    dist = np.zeros(5) if dist_coeffs is None else np.asarray(dist_coeffs, dtype=np.float64)
    candidates: dict[str, tuple[FloatArray, FloatArray, float]] = {}
    try:
        ok, rvec, tvec = cv2.solvePnP(obj, img, camera_matrix_px, dist, flags=cv2.SOLVEPNP_EPNP)
        if ok:
            refined = _refined(obj, img, np.asarray(rvec, dtype=np.float64), np.asarray(tvec, dtype=np.float64),
                               camera_matrix_px, dist)
            if refined is not None:
                candidates["epnp+lm"] = refined
    except cv2.error:
        pass
    try:
        count, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, camera_matrix_px, dist, flags=cv2.SOLVEPNP_IPPE)
        best: tuple[FloatArray, FloatArray, float] | None = None
        for index in range(count):
            refined = _refined(obj, img, np.asarray(rvecs[index], dtype=np.float64),
                               np.asarray(tvecs[index], dtype=np.float64), camera_matrix_px, dist)
            if refined is not None and (best is None or refined[2] < best[2]):
                best = refined
        if best is not None:
            candidates["ippe+lm"] = best
    except cv2.error:
        pass
    if not candidates:
        return None
    method = min(candidates, key=lambda key: candidates[key][2])
    rvec, tvec, rms = candidates[method]
    rotation, _ = cv2.Rodrigues(rvec)
    disagreement = 0.0
    if len(candidates) == 2:
        other = candidates["ippe+lm" if method == "epnp+lm" else "epnp+lm"]
        other_rotation, _ = cv2.Rodrigues(other[0])
        disagreement = rotation_angle_deg(rotation.T @ other_rotation)
    return PlanarPose(matrix_from_rotation_translation(rotation, tvec.reshape(3)), rms, method, disagreement)


def pose_std(
    object_points_m: FloatArray, image_points_px: FloatArray, object2camera: FloatArray, camera_matrix_px: FloatArray,
    sigma_px: float,
) -> tuple[float, float]:
    """First-order standard deviation of a pose from its measured points.

    Covariance ``sigma^2 (J^T J)^-1`` with J the derivative of the reprojections with respect
    to (rotation vector, translation), ideal camera. Returns (largest position standard
    deviation in mm, largest rotation standard deviation in degrees); inf when singular.
    """
    obj = np.ascontiguousarray(object_points_m, dtype=np.float64).reshape(-1, 3)
    rvec, _ = cv2.Rodrigues(object2camera[:3, :3])
    tvec = object2camera[:3, 3].reshape(3, 1)
    _, jacobian = cv2.projectPoints(obj, rvec, tvec, camera_matrix_px, np.zeros(5))
    pose_jacobian = jacobian[:, :6]
    try:
        covariance = sigma_px**2 * np.linalg.inv(pose_jacobian.T @ pose_jacobian)
    except np.linalg.LinAlgError:
        return float("inf"), float("inf")
    rotation_var = float(np.linalg.eigvalsh(covariance[:3, :3]).max())
    position_var = float(np.linalg.eigvalsh(covariance[3:, 3:]).max())
    return float(np.sqrt(max(position_var, 0.0)) * 1000.0), float(np.degrees(np.sqrt(max(rotation_var, 0.0))))
