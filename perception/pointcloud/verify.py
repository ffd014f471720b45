"""Hypothesis verification (the paper's section II-B.3): which model points the camera would
see under a pose (normals facing it, nothing measured in front of them: occlusion reasoning on
the depth image, i.e. ray casting into the scene), and the normal-weighted point-to-point
error between those and the segment, eq. (2): ``d(p_obj, p_seg) (2 - n_obj . n_seg)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

FloatArray = NDArray[np.float64]


def visible_model_points(points_camera: FloatArray, normals_camera: FloatArray, depth_m: NDArray[np.floating],
                         camera_matrix_px: FloatArray, occlusion_tolerance_m: float) -> NDArray[np.bool_]:
    """Which model points (N, 3) in the camera frame, with normals (N, 3), the camera sees: in
    front of it, facing it, inside the image, and not behind a measured surface (the depth at
    their pixel is at most ``occlusion_tolerance_m`` closer). Pixels without depth count as
    not seen. Returns a boolean mask (N,)."""
    pts = np.asarray(points_camera, float)
    k = np.asarray(camera_matrix_px, float)
    z = pts[:, 2]
    facing = np.einsum("ij,ij->i", normals_camera, -pts) > 0
    ok = (z > 1e-3) & facing
    u = np.full(len(pts), -1, dtype=np.int64)
    v = np.full(len(pts), -1, dtype=np.int64)
    u[ok] = np.rint(k[0, 0] * pts[ok, 0] / z[ok] + k[0, 2]).astype(np.int64)
    v[ok] = np.rint(k[1, 1] * pts[ok, 1] / z[ok] + k[1, 2]).astype(np.int64)
    h, w = depth_m.shape
    ok &= (u >= 0) & (u < w) & (v >= 0) & (v < h)
    measured = np.full(len(pts), np.nan)
    measured[ok] = depth_m[v[ok], u[ok]]
    ok &= np.isfinite(measured)
    ok[ok] = measured[ok] >= z[ok] - occlusion_tolerance_m
    return ok


@dataclass(frozen=True)
class Verification:
    """How well a posed model explains a segment.

    Attributes:
        score_m: weighted RMS of eq. (2) over the visible model points (distances capped at
            ``max_distance_m``), m; lower is better.
        model_inlier_fraction: visible model points with a segment point within ``inlier_m``.
        scene_inlier_fraction: segment points with a visible model point within ``inlier_m``.
        visible_points: number of visible model points.
    """

    score_m: float
    model_inlier_fraction: float
    scene_inlier_fraction: float
    visible_points: int


def normal_weighted_error(model_points: FloatArray, model_normals: FloatArray, scene_points: FloatArray,
                          scene_normals: FloatArray, inlier_m: float, max_distance_m: float) -> Verification:
    """Eq. (2) between visible model points and segment points, both (N, 3) in one frame with
    unit normals oriented alike (e.g. toward the camera)."""
    if len(model_points) == 0 or len(scene_points) == 0:
        return Verification(float("inf"), 0.0, 0.0, len(model_points))
    d, idx = cKDTree(scene_points).query(model_points)
    cos = np.einsum("ij,ij->i", model_normals, scene_normals[idx])
    penalty = np.minimum(d, max_distance_m) * (2.0 - np.clip(cos, -1.0, 1.0))
    back, _ = cKDTree(model_points).query(scene_points)
    return Verification(float(np.sqrt(np.mean(penalty ** 2))), float(np.mean(d < inlier_m)),
                        float(np.mean(back < inlier_m)), len(model_points))
