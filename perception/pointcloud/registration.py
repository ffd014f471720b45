"""Registration: PCA frames (the first guess) and ICP of a scene segment onto a part model.

ICP here moves the *scene* points onto the model (every segment point has a counterpart on the
model surface, while most model points are hidden from the camera), minimising point-to-plane
distances with a small point-to-point term that keeps sliding along flat faces in check
(Chen & Medioni 1992 with a Tikhonov-like blend), with Tukey weights against outliers and a
correspondence distance that shrinks from coarse to fine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]

#: proper rotations that flip PCA axes: the four frames sharing a PCA decomposition
PCA_FLIPS = tuple(np.diag(d) for d in ((1.0, 1.0, 1.0), (-1.0, -1.0, 1.0), (-1.0, 1.0, -1.0), (1.0, -1.0, -1.0)))


def pca_frame(points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """PCA frame of points (N, 3): origin at the centroid, x, y, z along the principal axes by
    decreasing variance (z = x cross y); and the extents (3,) of the bounding box along them.
    Returns (pca2frame (4, 4), extents_m (3,))."""
    pts = np.asarray(points, float)
    centre = pts.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((pts - centre).T))
    x, y = vecs[:, 2], vecs[:, 1]
    rot = np.column_stack([x, y, np.cross(x, y)])
    local = (pts - centre) @ rot
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = centre + rot @ ((local.max(axis=0) + local.min(axis=0)) / 2)  # box centre
    return out, local.max(axis=0) - local.min(axis=0)


@dataclass(frozen=True)
class IcpResult:
    """``part2scene`` (4, 4); ``rms_m``: RMS point-to-plane residual of the inliers;
    ``inlier_fraction``: share of the scene points matched within the final distance;
    ``iterations``: iterations run."""

    part2scene: FloatArray
    rms_m: float
    inlier_fraction: float
    iterations: int


def _se3_exp(xi: FloatArray) -> FloatArray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(xi[:3]).as_matrix()
    out[:3, 3] = xi[3:]
    return out


def icp_scene_to_model(scene: FloatArray, model_points: FloatArray, model_normals: FloatArray,
                       part2scene0: FloatArray, distances_m: tuple[float, ...] = (0.02, 0.01, 0.006, 0.004),
                       iterations_per_stage: int = 8, point_weight: float = 0.1,
                       model_tree: cKDTree | None = None) -> IcpResult:
    """Refine ``part2scene0`` so the scene points (N, 3) lie on the model surface.

    Args:
        scene: segment points in the scene frame (e.g. base), m.
        model_points, model_normals: (M, 3) samples of the model and their outward normals,
            part frame.
        part2scene0: first guess, (4, 4).
        distances_m: correspondence distances, one stage each, coarse to fine (Tukey's c).
        point_weight: weight of the point-to-point term next to the point-to-plane one.
        model_tree: a prebuilt ``cKDTree`` of ``model_points``.
    """
    tree = model_tree if model_tree is not None else cKDTree(model_points)
    scene2part = np.linalg.inv(part2scene0)
    pts = np.asarray(scene, float)
    it = 0
    rms, frac = float("inf"), 0.0
    for c in distances_m:
        for _ in range(iterations_per_stage):
            it += 1
            s = pts @ scene2part[:3, :3].T + scene2part[:3, 3]
            dist, idx = tree.query(s, distance_upper_bound=c)
            ok = np.isfinite(dist)
            if ok.sum() < 6:
                break
            s, m, n = s[ok], model_points[idx[ok]], model_normals[idx[ok]]
            d = s - m
            r_plane = np.einsum("ij,ij->i", d, n)
            w = (1 - (dist[ok] / c) ** 2) ** 2  # Tukey biweight on the distance
            # Gauss-Newton in xi = (rotation, translation) about the part frame's origin:
            # point-to-plane rows J = [s x n, n], point-to-point rows J = [-[s]x, I]
            j_plane = np.column_stack([np.cross(s, n), n])
            h = (j_plane * w[:, None]).T @ j_plane
            g = (j_plane * w[:, None]).T @ r_plane
            sw = s * w[:, None]
            h_rr = np.eye(3) * float(np.einsum("i,ij,ij->", w, s, s)) - sw.T @ s
            cs = sw.sum(axis=0)
            skew_sum = np.array([[0.0, -cs[2], cs[1]], [cs[2], 0.0, -cs[0]], [-cs[1], cs[0], 0.0]])
            h_point = np.block([[h_rr, skew_sum], [skew_sum.T, np.eye(3) * float(w.sum())]])
            g_point = np.concatenate([np.cross(s, d * w[:, None]).sum(axis=0), (d * w[:, None]).sum(axis=0)])
            h += point_weight * h_point
            g += point_weight * g_point
            xi = -np.linalg.solve(h + 1e-9 * np.eye(6), g)
            scene2part = _se3_exp(xi) @ scene2part
            rms = float(np.sqrt(np.average(r_plane ** 2, weights=w))) if w.sum() > 0 else float("inf")
            frac = float(ok.mean())
            if np.linalg.norm(xi[:3]) < 2e-5 and np.linalg.norm(xi[3:]) < 3e-6:  # 0.001 deg, 3 um
                break
    return IcpResult(np.linalg.inv(scene2part), rms, frac, it)
