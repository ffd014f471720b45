"""Synthetic tag views with known pose, for benchmarks and tests (no simulator needed).

A view is rendered by warping a tag template into a pinhole camera image: the template is
mapped onto the tag plane (template pixel centre (u, v) in OpenCV coordinates <-> tag point
((u + 0.5) * sx, (v + 0.5) * sy, 0), with ``sx = tag_width / template_width_px``), projected
with ``K [r1 r2 t]``, rendered at 3x resolution and area-averaged down (so edges are
anti-aliased as a real sensor would), blurred and given Gaussian noise. The returned truth is
``tag2camera`` (4x4, metres) and the four corner pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from perception.camera import CameraIntrinsics
from perception.geometry import matrix_from_rotation_translation
from perception.tag.homography import apply_homography, template_corners_px, template_to_tag_m

FloatArray = NDArray[np.float64]
_SUPERSAMPLE = 3


def make_tag_template(width_px: int = 340, height_px: int = 240, seed: int = 0) -> NDArray[np.uint8]:
    """A printed-label-like grey template: white card, dark frame, text and random shapes.

    Returns:
        uint8 image, shape (height_px, width_px). Deterministic for a given ``seed``.
    """
    rng = np.random.default_rng(seed)
    image = np.full((height_px, width_px), 235, np.uint8)
    scale = min(width_px, height_px) / 240.0
    border = max(2, round(8 * scale))
    cv2.rectangle(image, (border, border), (width_px - 1 - border, height_px - 1 - border), 30, max(1, border // 2))
    for _ in range(18):
        kind = rng.integers(3)
        colour = int(rng.integers(0, 140))
        centre = (int(rng.integers(border * 3, width_px - border * 3)),
                  int(rng.integers(border * 3, height_px - border * 3)))
        size = int(rng.integers(int(6 * scale), int(26 * scale)))
        if kind == 0:
            cv2.circle(image, centre, size, colour, -1 if rng.random() < 0.5 else 2, cv2.LINE_AA)
        elif kind == 1:
            angle = float(rng.uniform(0, 180))
            box = cv2.boxPoints((centre, (size * 2.0, size * 0.8), angle)).astype(np.int32)
            cv2.fillPoly(image, [box], colour, cv2.LINE_AA)
        else:
            points = rng.integers(-size, size, size=(3, 2)) + np.array(centre)
            cv2.fillPoly(image, [points.astype(np.int32)], colour, cv2.LINE_AA)
    words = ["EV", "CHG", "22kW", "TYPE2", "AC"]
    for index in range(4):
        origin = (int(rng.integers(border * 3, width_px // 2)),
                  int(rng.integers(int(40 * scale), height_px - border * 3)))
        text = words[int(rng.integers(len(words)))] + str(index)
        cv2.putText(image, text, origin, cv2.FONT_HERSHEY_SIMPLEX, 0.9 * scale, 20, max(1, int(2 * scale)), cv2.LINE_AA)
    return image


def make_background(image_size_px: tuple[int, int], rng: np.random.Generator) -> NDArray[np.uint8]:
    """A car-body-like background: smooth shading plus a few soft-edged shapes, uint8 (H, W)."""
    width, height = image_size_px
    low = rng.uniform(40, 200, size=(6, 8)).astype(np.float32)
    image = cv2.resize(low, (width, height), interpolation=cv2.INTER_CUBIC)
    for _ in range(int(rng.integers(4, 10))):
        centre = (int(rng.integers(0, width)), int(rng.integers(0, height)))
        axes = (int(rng.integers(10, 120)), int(rng.integers(10, 120)))
        angle, shade = float(rng.uniform(0, 180)), float(rng.uniform(20, 230))
        cv2.ellipse(image, centre, axes, angle, 0, 360, shade, -1, cv2.LINE_AA)
    image = cv2.GaussianBlur(image, (0, 0), 1.5)
    return np.clip(image, 0, 255).astype(np.uint8)


def template_to_image_homography(
    camera: CameraIntrinsics, tag2camera: FloatArray, template_size_px: tuple[int, int],
    tag_size_mm: tuple[float, float],
) -> FloatArray:
    """Homography (3x3) taking template pixels to image pixels for a tag at ``tag2camera`` (m)."""
    scale = template_to_tag_m(template_size_px, tag_size_mm)
    plane = np.column_stack([tag2camera[:3, 0], tag2camera[:3, 1], tag2camera[:3, 3]])
    homography = camera.camera_matrix_px @ plane @ scale
    return homography / homography[2, 2]


@dataclass(frozen=True)
class SyntheticView:
    """One rendered view with its ground truth.

    Attributes:
        image: uint8 grey image, shape (H, W).
        tag2camera: true tag pose, 4x4, metres.
        corners_px: true image positions of A, B, C, D, shape (4, 2), pixels.
    """

    image: NDArray[np.uint8]
    tag2camera: FloatArray
    corners_px: FloatArray


def render_tag_view(
    template: NDArray[np.uint8],
    tag2camera: FloatArray,
    camera: CameraIntrinsics,
    tag_size_mm: tuple[float, float] = (34.0, 24.0),
    background: NDArray[np.uint8] | None = None,
    blur_sigma_px: float = 0.0,
    noise_sigma: float = 0.0,
    rng: np.random.Generator | None = None,
) -> SyntheticView:
    """Render the template at ``tag2camera`` (4x4, m) through an undistorted ``camera``.

    ``noise_sigma`` is in grey levels (0-255), ``blur_sigma_px`` in output pixels.
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    width, height = camera.image_size_px
    homography = template_to_image_homography(camera, tag2camera, (template.shape[1], template.shape[0]), tag_size_mm)
    s = _SUPERSAMPLE
    to_super = np.array([[s, 0, (s - 1) / 2.0], [0, s, (s - 1) / 2.0], [0, 0, 1.0]])
    base = background if background is not None else np.full((height, width), 128, np.uint8)
    canvas = cv2.resize(base, (width * s, height * s), interpolation=cv2.INTER_LINEAR)
    cv2.warpPerspective(template, to_super @ homography, (width * s, height * s), dst=canvas,
                        flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_TRANSPARENT)
    image = np.asarray(cv2.resize(canvas, (width, height), interpolation=cv2.INTER_AREA), dtype=np.float32)
    if blur_sigma_px > 0:
        image = np.asarray(cv2.GaussianBlur(image, (0, 0), blur_sigma_px), dtype=np.float32)
    if noise_sigma > 0:
        image = image + rng.normal(0.0, noise_sigma, image.shape).astype(np.float32)
    corners = apply_homography(homography, template_corners_px((template.shape[1], template.shape[0])))
    return SyntheticView(np.clip(image, 0, 255).astype(np.uint8), tag2camera.copy(), corners)


def random_tag_pose(
    rng: np.random.Generator,
    camera: CameraIntrinsics,
    distance_m: float = 0.2,
    max_tilt_deg: float = 30.0,
    max_roll_deg: float = 30.0,
    tag_size_mm: tuple[float, float] = (34.0, 24.0),
    margin_px: float = 20.0,
) -> FloatArray:
    """A random ``tag2camera`` with the tag centre at ``distance_m`` along a random ray.

    The tag faces the camera, tilted by up to ``max_tilt_deg`` about a random in-plane axis and
    rolled by up to ``max_roll_deg`` about its normal; the ray is drawn so that the whole tag
    stays ``margin_px`` inside the image. Returns a 4x4 transform in metres.
    """
    width, height = camera.image_size_px
    half_diag_px = 0.5 * np.hypot(*tag_size_mm) / 1000.0 * camera.camera_matrix_px[0, 0] / distance_m
    reach = half_diag_px / np.cos(np.radians(max_tilt_deg)) + margin_px
    u = rng.uniform(reach, width - reach)
    v = rng.uniform(reach, height - reach)
    ray = np.linalg.solve(camera.camera_matrix_px, np.array([u, v, 1.0]))
    ray /= np.linalg.norm(ray)
    tilt_axis_angle = rng.uniform(0, 2 * np.pi)
    tilt_axis = np.array([np.cos(tilt_axis_angle), np.sin(tilt_axis_angle), 0.0])
    tilt = Rotation.from_rotvec(tilt_axis * np.radians(rng.uniform(0, max_tilt_deg)))
    roll = Rotation.from_rotvec([0.0, 0.0, np.radians(rng.uniform(-max_roll_deg, max_roll_deg))])
    rotation = (tilt * roll).as_matrix()
    centre_tag = np.array([tag_size_mm[0] / 2000.0, tag_size_mm[1] / 2000.0, 0.0])
    translation = ray * distance_m - rotation @ centre_tag
    return matrix_from_rotation_translation(rotation, translation)


def random_tag_views(
    template: NDArray[np.uint8],
    count: int,
    camera: CameraIntrinsics | None = None,
    seed: int = 0,
    distance_m: float = 0.2,
    max_tilt_deg: float = 30.0,
    blur_sigma_px: float = 0.6,
    noise_sigma: float = 2.0,
    tag_size_mm: tuple[float, float] = (34.0, 24.0),
) -> list[SyntheticView]:
    """``count`` random views (default camera: f = 600 px, 640x480) with seeded backgrounds."""
    camera = camera if camera is not None else CameraIntrinsics.pinhole(600.0)
    rng = np.random.default_rng(seed)
    views = []
    for _ in range(count):
        pose = random_tag_pose(rng, camera, distance_m, max_tilt_deg, tag_size_mm=tag_size_mm)
        background = make_background(camera.image_size_px, rng)
        views.append(render_tag_view(template, pose, camera, tag_size_mm, background, blur_sigma_px, noise_sigma, rng))
    return views


def distort_image(ideal: NDArray[np.uint8], camera: CameraIntrinsics) -> NDArray[np.uint8]:
    """The image ``camera`` (with its distortion) would record of a scene whose ideal pinhole
    image (same K, no distortion) is ``ideal``. Used to test undistortion end to end."""
    width, height = camera.image_size_px
    grid = np.stack(np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64)), axis=-1)
    ideal_positions = camera.undistort_pixels(grid.reshape(-1, 2)).reshape(height, width, 2).astype(np.float32)
    distorted = cv2.remap(ideal, ideal_positions[..., 0], ideal_positions[..., 1], cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REPLICATE)
    return np.asarray(distorted, dtype=np.uint8)
