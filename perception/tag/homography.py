"""Robust homography fitting (RANSAC) and checks that reject degenerate or implausible fits."""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.errors import NotFoundReason, TagNotFound

FloatArray = NDArray[np.float64]


def template_corners_px(template_size_px: tuple[int, int]) -> FloatArray:
    """The template's outer corners A, B, C, D in OpenCV pixel coordinates, shape (4, 2).

    OpenCV puts the centre of pixel (0, 0) at (0, 0), so the image's outer corner, the
    tag's corner A, is at (-0.5, -0.5) and C at (W - 0.5, H - 0.5). (In pixel-edge
    coordinates these are the (0, 0), (W, 0), (W, H), (0, H) of the issue.)
    """
    width, height = template_size_px
    return np.array([[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]]) - 0.5


def template_to_tag_m(template_size_px: tuple[int, int], tag_size_mm: tuple[float, float]) -> FloatArray:
    """3x3 affine map from template pixels (OpenCV coordinates) to tag-plane metres (x, y, 1)."""
    sx = tag_size_mm[0] / 1000.0 / template_size_px[0]
    sy = tag_size_mm[1] / 1000.0 / template_size_px[1]
    return np.array([[sx, 0.0, 0.5 * sx], [0.0, sy, 0.5 * sy], [0.0, 0.0, 1.0]])


def apply_homography(homography: FloatArray, points_px: FloatArray) -> FloatArray:
    """Map points (N, 2) through a 3x3 homography; returns (N, 2)."""
    pts = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    projected = np.column_stack([pts, np.ones(len(pts))]) @ np.asarray(homography, dtype=np.float64).T
    return projected[:, :2] / projected[:, 2:3]


def fit_homography(
    template_points_px: FloatArray,
    image_points_px: FloatArray,
    threshold_px: float,
    min_inliers: int,
    max_iterations: int = 5000,
    confidence: float = 0.999,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """RANSAC homography from template to image points, refined on the inliers.

    Returns:
        (homography 3x3 normalised so H[2, 2] = 1, inlier mask (M,)).

    Raises:
        TagNotFound: TOO_FEW_MATCHES (fewer than ``min_inliers`` matches), TOO_FEW_INLIERS or
            DEGENERATE_HOMOGRAPHY (RANSAC found no model).
    """
    count = len(template_points_px)
    if count < max(4, min_inliers):
        raise TagNotFound(NotFoundReason.TOO_FEW_MATCHES,
                          f"{count} ratio-test matches, need at least {max(4, min_inliers)}")
    homography, mask = cv2.findHomography(
        template_points_px.astype(np.float32), image_points_px.astype(np.float32), cv2.RANSAC,
        threshold_px, maxIters=max_iterations, confidence=confidence,
    )
    if homography is None or mask is None:
        raise TagNotFound(NotFoundReason.DEGENERATE_HOMOGRAPHY, f"RANSAC found no homography among {count} matches")
    inliers = mask.ravel().astype(bool)
    if int(inliers.sum()) < min_inliers:
        raise TagNotFound(NotFoundReason.TOO_FEW_INLIERS,
                          f"{int(inliers.sum())} of {count} matches are RANSAC inliers, need {min_inliers}")
    # least-squares refit on the inliers only (findHomography's own refinement uses them too;
    # this keeps the result independent of the RANSAC draw for well-conditioned data)
    refit, _ = cv2.findHomography(template_points_px[inliers], image_points_px[inliers], 0)
    if refit is not None and np.all(np.isfinite(refit)):
        homography = refit
    return homography / homography[2, 2], inliers


def transfer_rms_px(homography: FloatArray, template_points_px: FloatArray, image_points_px: FloatArray) -> float:
    """RMS distance between image points and template points mapped through ``homography``, px."""
    if len(template_points_px) == 0:
        return float("nan")
    residual = apply_homography(homography, template_points_px) - image_points_px
    return float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))


def check_homography(
    homography: FloatArray,
    template_size_px: tuple[int, int],
    min_area_px: float = 200.0,
    max_anisotropy: float = 8.0,
) -> FloatArray:
    """Reject homographies that cannot be a view of the template; return the image corners.

    Checks: finite; the plane does not cross the camera's horizon inside the template (all
    corner depths have one sign); the corner quad keeps the template's orientation (no mirror),
    is convex and covers at least ``min_area_px``; the local stretch at the template centre is
    at most ``max_anisotropy`` (ratio of singular values; 8 is a ~83 degree oblique view).

    Raises:
        TagNotFound: DEGENERATE_HOMOGRAPHY with the failed check in the detail.
    """
    def reject(detail: str) -> TagNotFound:
        return TagNotFound(NotFoundReason.DEGENERATE_HOMOGRAPHY, detail)

    if not np.all(np.isfinite(homography)):
        raise reject("homography has non-finite entries")
    corners = template_corners_px(template_size_px)
    depths = np.column_stack([corners, np.ones(4)]) @ homography[2]
    if not (np.all(depths > 0) or np.all(depths < 0)):
        raise reject("the fitted plane crosses the horizon inside the tag")
    image_corners = apply_homography(homography, corners)
    edges = np.roll(image_corners, -1, axis=0) - image_corners
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    if not np.all(turns > 0):
        raise reject("corner quadrilateral is mirrored or not convex")
    x, y = image_corners[:, 0], image_corners[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if area < min_area_px:
        raise reject(f"tag covers {area:.0f} px^2, need at least {min_area_px:.0f} px^2")
    centre = np.array(template_size_px, dtype=np.float64) / 2.0
    jacobian = _jacobian(homography, centre)
    singular = np.linalg.svd(jacobian, compute_uv=False)
    if singular[1] <= 0 or singular[0] / singular[1] > max_anisotropy:
        ratio = singular[0] / singular[1] if singular[1] > 0 else float("inf")
        raise reject(f"local stretch {ratio:.1f} exceeds {max_anisotropy:.1f}")
    return image_corners


def _jacobian(homography: FloatArray, point: FloatArray) -> FloatArray:
    """2x2 derivative of the homography mapping at ``point``."""
    x = np.array([point[0], point[1], 1.0])
    numerator = homography[:2] @ x
    denominator = homography[2] @ x
    return (homography[:2, :2] * denominator - np.outer(numerator, homography[2, :2])) / denominator**2
