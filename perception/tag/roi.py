"""Regions of interest for the feature search, from a pixel box or a predicted pose."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.camera import CameraIntrinsics
from perception.errors import NotFoundReason, TagNotFound
from perception.geometry import as_transform, transform_points
from perception.tag.types import TagGeometry

FloatArray = NDArray[np.float64]
Box = tuple[int, int, int, int]


def clip_box(box_px: ArrayLike, image_size_px: tuple[int, int], min_side_px: int = 16) -> Box:
    """Clip (x0, y0, x1, y1) to the image (x1, y1 exclusive); integers.

    Raises:
        TagNotFound: OUTSIDE_IMAGE when less than ``min_side_px`` remains in either direction.
    """
    x0, y0, x1, y1 = (float(v) for v in np.asarray(box_px, dtype=np.float64).reshape(4))
    width, height = image_size_px
    clipped = (int(max(0, np.floor(x0))), int(max(0, np.floor(y0))),
               int(min(width, np.ceil(x1))), int(min(height, np.ceil(y1))))
    if clipped[2] - clipped[0] < min_side_px or clipped[3] - clipped[1] < min_side_px:
        box = tuple(round(v, 1) for v in (x0, y0, x1, y1))
        raise TagNotFound(NotFoundReason.OUTSIDE_IMAGE, f"region of interest {box} "
                          f"leaves less than {min_side_px} px inside the {width}x{height} image")
    return clipped


def box_around_points(points_px: ArrayLike, margin_fraction: float = 0.5, min_margin_px: float = 24.0) -> FloatArray:
    """Bounding box of points (N, 2) grown by ``margin_fraction`` of its size (at least ``min_margin_px``)."""
    pts = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    low, high = pts.min(axis=0), pts.max(axis=0)
    margin = np.maximum((high - low) * margin_fraction, min_margin_px)
    return np.concatenate([low - margin, high + margin])


def roi_from_prediction(
    predicted_tag2camera: ArrayLike,
    camera: CameraIntrinsics,
    geometry: TagGeometry,
    margin_fraction: float = 0.5,
    min_margin_px: float = 24.0,
) -> Box:
    """Search box around the tag as it would appear at ``predicted_tag2camera`` (4x4, metres).

    The margin absorbs the prediction's error: with the default 50 % a tag 100 px wide may be
    off by 50 px (~17 mm at 0.2 m with f = 600 px) and still be inside the box.

    Raises:
        TagNotFound: OUTSIDE_IMAGE when the predicted tag is behind the camera or out of view.
    """
    pose = as_transform(predicted_tag2camera, "predicted_tag2camera")
    corners_camera = transform_points(pose, geometry.corners_m())
    if np.any(corners_camera[:, 2] <= 0):
        raise TagNotFound(NotFoundReason.OUTSIDE_IMAGE, "the predicted tag pose is behind the camera")
    corners_px = camera.project(corners_camera)
    return clip_box(box_around_points(corners_px, margin_fraction, min_margin_px), camera.image_size_px)


def search_box(
    roi_px: ArrayLike | None,
    predicted_tag2camera: ArrayLike | None,
    camera: CameraIntrinsics,
    geometry: TagGeometry,
    margin_fraction: float = 0.5,
) -> Box | None:
    """The box a detector searches: the caller's ``roi_px``, else the projection of
    ``predicted_tag2camera`` with a margin, else None (the whole frame)."""
    if roi_px is not None:
        return clip_box(roi_px, camera.image_size_px)
    if predicted_tag2camera is not None:
        return roi_from_prediction(predicted_tag2camera, camera, geometry, margin_fraction)
    return None
