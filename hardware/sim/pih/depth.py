"""The fixed depth camera of the peg-in-hole table: PyBullet's depth buffer turned into metric
depth, with the noise and dropouts of a structured-light sensor.

- Metric depth from the OpenGL depth buffer ``d`` in [0, 1] of the render's projection:
  ``z = far near / (far - (far - near) d)`` (the z coordinate in the optical frame, metres).
- Noise: Gaussian, std ``noise_const_m + noise_quad_m_per_m2 (z - 0.4)^2`` per pixel (the
  Kinect's axial noise, Nguyen et al. 2012: ~1.5 mm at 0.8 m), times the scenario's factor.
- Dropouts: ``dropout_fraction`` of the pixels at random, and with ``edge_dropout_probability``
  the pixels next to a neighbour ``edge_jump_m`` farther away (the shadow a projector leaves at
  depth edges); pixels outside ``[near_m, far_m]``. Dropped pixels are NaN.

The camera's intrinsics are exact (the render is built from K, as the wrist camera's).
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from hardware.interface import CameraIntrinsics
from hardware.sim import camera as cam
from hardware.sim.pih.config import DepthCameraSettings
from hardware.transforms import FloatArray

#: the renderer's own clip planes (the sensor's valid range is checked afterwards)
_CLIP_NEAR_M = 0.05
_CLIP_FAR_M = 5.0


def depth_intrinsics(s: DepthCameraSettings) -> CameraIntrinsics:
    """Intrinsics of the depth image: fx = fy, principal point at the image centre."""
    k = np.array([[s.fx_px, 0.0, (s.width_px - 1) / 2], [0.0, s.fx_px, (s.height_px - 1) / 2], [0.0, 0.0, 1.0]])
    return CameraIntrinsics(s.width_px, s.height_px, k, np.zeros(5))


def camera2base_look_at(position_m: tuple[float, float, float], look_at_m: tuple[float, float, float]) -> FloatArray:
    """Optical frame (z toward ``look_at_m``, x to the right with base z as 'up') in ``base``."""
    pos = np.asarray(position_m, float)
    z = np.asarray(look_at_m, float) - pos
    z /= np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0])
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6:  # looking straight down: image x along base +y... pick base x
        x = np.array([0.0, -1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    out = np.eye(4)
    out[:3, :3] = np.column_stack([x, y, z])
    out[:3, 3] = pos
    return out


def render_depth_m(client: int, intr: CameraIntrinsics, camera2base: FloatArray) -> NDArray[np.float32]:
    """Noise-free metric depth (H, W) float32 along the optical axis. Blocks ~50-80 ms at
    640 x 480 (TinyRenderer)."""
    _, _, _, depth_buffer, _ = p.getCameraImage(
        intr.width_px, intr.height_px, cam.view_matrix_gl(camera2base),
        cam.projection_matrix_gl(intr, _CLIP_NEAR_M, _CLIP_FAR_M), shadow=0,
        renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=client)
    d = np.asarray(depth_buffer, dtype=np.float64).reshape(intr.height_px, intr.width_px)
    z = _CLIP_FAR_M * _CLIP_NEAR_M / (_CLIP_FAR_M - (_CLIP_FAR_M - _CLIP_NEAR_M) * d)
    return z.astype(np.float32)


def add_sensor_effects(depth_m: NDArray[np.float32], s: DepthCameraSettings, noise_scale: float,
                       rng: np.random.Generator) -> NDArray[np.float32]:
    """The sensor's view of a noise-free depth image: noise, dropouts, range (see the module
    docstring). Always draws the same number of random values for a given image size."""
    z = depth_m.astype(np.float64)
    std = noise_scale * (s.noise_const_m + s.noise_quad_m_per_m2 * (z - 0.4) ** 2)
    noisy = z + rng.standard_normal(z.shape) * std
    lost = rng.random(z.shape) < s.dropout_fraction
    jump = np.zeros(z.shape, dtype=bool)
    pad = np.pad(z, 1, mode="edge")
    for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        neighbour = pad[1 + dv:1 + dv + z.shape[0], 1 + du:1 + du + z.shape[1]]
        jump |= neighbour - z > s.edge_jump_m
    lost |= jump & (rng.random(z.shape) < s.edge_dropout_probability)
    lost |= (z < s.near_m) | (z > s.far_m) | ~np.isfinite(z)
    noisy[lost] = math.nan
    return noisy.astype(np.float32)
