"""Scene segmentation: the dominant plane (the table) by RANSAC, then Euclidean clusters of
what stands on it (PCL's ``SACSegmentation`` + ``EuclideanClusterExtraction``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from perception.errors import InvalidInput

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Plane:
    """The plane ``normal . x + offset_m = 0`` (unit normal) and the indices of its inliers."""

    normal: FloatArray
    offset_m: float
    inliers: NDArray[np.int64]

    def signed_distance_m(self, points: FloatArray) -> FloatArray:
        """Signed distance of points (N, 3) to the plane, m (> 0 on the normal's side)."""
        return np.asarray(points, float) @ self.normal + self.offset_m


def fit_plane_ransac(points: FloatArray, threshold_m: float, iterations: int, rng: np.random.Generator,
                     toward: FloatArray | None = None) -> Plane:
    """The plane with the most points within ``threshold_m``, refined by least squares on its
    inliers. ``toward`` (3,), optional: a point the normal is turned to face (e.g. the
    camera). Raises InvalidInput with fewer than 3 points."""
    pts = np.asarray(points, float)
    if len(pts) < 3:
        raise InvalidInput(f"expected at least 3 points to fit a plane, got {len(pts)}")
    best_count, best = -1, (np.array([0.0, 0.0, 1.0]), 0.0)
    picks = rng.integers(0, len(pts), size=(iterations, 3))
    a, b, c = pts[picks[:, 0]], pts[picks[:, 1]], pts[picks[:, 2]]
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    good = norms > 1e-9
    normals = normals[good] / norms[good, None]
    offsets = -np.einsum("ij,ij->i", normals, a[good])
    sample = pts if len(pts) <= 4000 else pts[rng.choice(len(pts), 4000, replace=False)]
    for start in range(0, len(normals), 64):  # score hypotheses on a sample, in batches
        dist = np.abs(sample @ normals[start:start + 64].T + offsets[start:start + 64])
        counts = np.count_nonzero(dist < threshold_m, axis=0)
        j = int(np.argmax(counts))
        if counts[j] > best_count:
            best_count, best = int(counts[j]), (normals[start + j], float(offsets[start + j]))
    normal, offset = best
    inliers = np.nonzero(np.abs(pts @ normal + offset) < threshold_m)[0]
    if len(inliers) >= 3:  # least-squares refit on the inliers
        sel = pts[inliers]
        centre = sel.mean(axis=0)
        normal = np.linalg.svd(sel - centre, full_matrices=False)[2][2]
        offset = -float(normal @ centre)
        inliers = np.nonzero(np.abs(pts @ normal + offset) < threshold_m)[0]
    if toward is not None and float(normal @ np.asarray(toward, float)) + offset < 0:
        normal, offset = -normal, -offset
    return Plane(normal, offset, inliers.astype(np.int64))


def euclidean_clusters(points: FloatArray, tolerance_m: float, min_size: int, max_size: int) -> list[NDArray[np.int64]]:
    """Groups of points connected by chains of neighbours closer than ``tolerance_m``, with
    ``min_size`` to ``max_size`` points, largest first (ties by the smallest index)."""
    pts = np.asarray(points, float)
    if len(pts) == 0:
        return []
    pairs = cKDTree(pts).query_pairs(tolerance_m, output_type="ndarray")
    n = len(pts)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else \
        coo_matrix((n, n))
    count, labels = connected_components(graph, directed=False)
    groups = [np.nonzero(labels == c)[0] for c in range(count)]
    groups = [g for g in groups if min_size <= len(g) <= max_size]
    groups.sort(key=lambda g: (-len(g), int(g[0])))
    return groups
