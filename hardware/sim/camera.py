"""The wrist camera: OpenCV intrinsics, the matching OpenGL matrices, TinyRenderer images.

Conventions: OpenCV pinhole, pixel centres at integer coordinates, ``u = fx X/Z + cx``,
``v = fy Y/Z + cy`` in the optical frame (z forward, x right, y down); row 0 of the image is
the top. TinyRenderer's own pixel convention was measured (ArUco and chessboard corners
rendered at known poses, sub-pixel detection): with the principal point shifted by
``(_PIXEL_SHIFT_X, _PIXEL_SHIFT_Y)`` = (0, 1) px in the OpenGL projection, corners land on
their ``K``-projection with a mean error below 0.15 px and a max below 1 px (tested).
"""

from __future__ import annotations

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from hardware.interface import CameraIntrinsics
from hardware.sim.config import CameraSettings
from hardware.transforms import FloatArray, invert

_GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])
_PIXEL_SHIFT_X = 0.0
_PIXEL_SHIFT_Y = 1.0


def intrinsics_from_settings(cam: CameraSettings) -> CameraIntrinsics:
    """Intrinsics (K, no distortion) of the configured camera."""
    cx = (cam.width_px - 1) / 2 if cam.cx_px is None else cam.cx_px
    cy = (cam.height_px - 1) / 2 if cam.cy_px is None else cam.cy_px
    k = np.array([[cam.fx_px, 0.0, cx], [0.0, cam.fy_px, cy], [0.0, 0.0, 1.0]])
    return CameraIntrinsics(cam.width_px, cam.height_px, k, np.zeros(5))


def projection_matrix_gl(intr: CameraIntrinsics, near_m: float, far_m: float) -> list[float]:
    """OpenGL projection matrix (column-major, 16 floats) equivalent to ``K``."""
    w, h = intr.width_px, intr.height_px
    k = intr.camera_matrix
    fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
    proj = np.zeros((4, 4))
    proj[0, 0] = 2 * fx / w
    proj[0, 2] = 1 - 2 * (cx + _PIXEL_SHIFT_X) / w
    proj[1, 1] = 2 * fy / h
    proj[1, 2] = 2 * (cy + _PIXEL_SHIFT_Y) / h - 1
    proj[2, 2] = -(far_m + near_m) / (far_m - near_m)
    proj[2, 3] = -2 * far_m * near_m / (far_m - near_m)
    proj[3, 2] = -1.0
    return proj.T.reshape(-1).tolist()


def view_matrix_gl(camera2base: FloatArray) -> list[float]:
    """OpenGL view matrix (column-major) of an OpenCV optical frame pose (4, 4) in ``base``."""
    view = _GL_FROM_CV @ invert(camera2base)
    return view.T.reshape(-1).tolist()


def render_rgb(client: int, intr: CameraIntrinsics, camera2base: FloatArray, near_m: float,
               far_m: float, light_direction: tuple[float, float, float],
               light: tuple[float, float, float]) -> NDArray[np.uint8]:
    """Render an RGB image (H, W, 3) uint8 with TinyRenderer. Blocks ~40-80 ms at 640x480."""
    ambient, diffuse, specular = light
    _, _, rgba, _, _ = p.getCameraImage(
        intr.width_px, intr.height_px, view_matrix_gl(camera2base),
        projection_matrix_gl(intr, near_m, far_m), lightDirection=list(light_direction),
        lightColor=[1, 1, 1], lightAmbientCoeff=ambient, lightDiffuseCoeff=diffuse,
        lightSpecularCoeff=specular, shadow=0, renderer=p.ER_TINY_RENDERER,
        flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=client)
    img = np.asarray(rgba, dtype=np.uint8).reshape(intr.height_px, intr.width_px, 4)
    return img[:, :, :3].copy()


def add_noise(
    image: NDArray[np.uint8], std_dn: float, rng: np.random.Generator
) -> NDArray[np.uint8]:
    """Add Gaussian pixel noise (std in digital numbers, one draw per pixel shared by the
    three channels, i.e. luminance noise), round and clip to [0, 255]."""
    if std_dn <= 0:
        return image
    noise = rng.standard_normal(image.shape[:2], dtype=np.float32)
    noise *= std_dn
    noisy = image.astype(np.float32)
    noisy += noise[:, :, None]
    np.rint(noisy, out=noisy)
    np.clip(noisy, 0, 255, out=noisy)
    return noisy.astype(np.uint8)


def project_points(intr: CameraIntrinsics, points_camera: FloatArray) -> FloatArray:
    """Project points (N, 3) in the optical frame to pixels (N, 2) with ``K``."""
    pts = np.asarray(points_camera, float)
    uvw = (intr.camera_matrix @ pts.T).T
    return uvw[:, :2] / uvw[:, 2:3]
