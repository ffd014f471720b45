"""Point clouds from depth images, voxel downsampling, normals.

Points are (N, 3) float64 arrays in metres, in the frame their name says (``points_camera``:
the OpenCV optical frame; ``points_base``: the robot base frame). Normals are unit (N, 3).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from perception.errors import InvalidInput

FloatArray = NDArray[np.float64]


def depth_to_points(depth_m: NDArray[np.floating], camera_matrix_px: FloatArray, stride: int = 1) -> FloatArray:
    """Back-project a depth image to points in the camera's optical frame.

    Args:
        depth_m: (H, W) distances along the optical axis, m; NaN, inf or <= 0 are skipped.
        camera_matrix_px: K (3, 3) of the depth image (no distortion).
        stride: use every ``stride``-th pixel along both image axes.

    Returns:
        (N, 3) points, m, in the optical frame (z forward, x right, y down).
    """
    depth = np.asarray(depth_m)
    if depth.ndim != 2:
        raise InvalidInput(f"depth_m: expected an (H, W) image, got shape {depth.shape}")
    if stride < 1:
        raise InvalidInput(f"stride: expected >= 1, got {stride}")
    k = np.asarray(camera_matrix_px, float)
    sub = depth[::stride, ::stride].astype(np.float64)
    v, u = np.nonzero(np.isfinite(sub) & (sub > 0))
    z = sub[v, u]
    u = u * stride
    v = v * stride
    x = (u - k[0, 2]) * z / k[0, 0]
    y = (v - k[1, 2]) * z / k[1, 1]
    return np.column_stack([x, y, z])


def transform_points(points: FloatArray, a2b: FloatArray) -> FloatArray:
    """Points (N, 3) in frame a -> frame b with the rigid transform ``a2b`` (4, 4)."""
    pts = np.asarray(points, float)
    return pts @ a2b[:3, :3].T + a2b[:3, 3]


def voxel_downsample(points: FloatArray, voxel_m: float) -> FloatArray:
    """One point per occupied cubic voxel of side ``voxel_m``: the centroid of its points
    (PCL's ``VoxelGrid``). The result is sorted by voxel index (deterministic)."""
    if voxel_m <= 0:
        raise InvalidInput(f"voxel_m: expected > 0, got {voxel_m}")
    pts = np.asarray(points, float)
    if len(pts) == 0:
        return pts.reshape(0, 3)
    keys = np.floor(pts / voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    sums = np.column_stack([np.bincount(inverse, weights=pts[:, i], minlength=len(counts)) for i in range(3)])
    return sums / counts[:, None]


def estimate_normals(points: FloatArray, viewpoint: FloatArray, k: int = 12) -> FloatArray:
    """Surface normals by PCA of the ``k`` nearest neighbours (the eigenvector of the smallest
    eigenvalue), turned to face ``viewpoint`` (3,), same frame as the points. (N, 3)."""
    pts = np.asarray(points, float)
    n = len(pts)
    if n < 3:
        return np.tile([0.0, 0.0, 1.0], (n, 1))
    kk = min(k, n)
    _, idx = cKDTree(pts).query(pts, k=kk)
    nb = pts[idx]  # (N, k, 3)
    centred = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred)
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]
    flip = np.einsum("ni,ni->n", normals, np.asarray(viewpoint, float) - pts) < 0
    normals[flip] *= -1
    return normals
