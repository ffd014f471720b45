"""Cached removal of lens distortion from whole frames (same camera matrix, no distortion)."""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.camera import CameraIntrinsics
from perception.errors import InvalidInput


class Undistorter:
    """Remaps frames to the ideal pinhole image of the same K; maps are built once per camera."""

    def __init__(self) -> None:
        self._key: tuple[bytes, bytes, tuple[int, int]] | None = None
        self._maps: tuple[NDArray, NDArray] | None = None

    def apply(self, grey: NDArray[np.uint8], camera: CameraIntrinsics) -> NDArray[np.uint8]:
        """The undistorted frame (the input itself when the camera has no distortion).

        Raises:
            InvalidInput: the frame size differs from ``camera.image_size_px``.
        """
        size = (grey.shape[1], grey.shape[0])
        if size != camera.image_size_px:
            raise InvalidInput(f"image is {size[0]}x{size[1]} px but the intrinsics are for "
                               f"{camera.image_size_px[0]}x{camera.image_size_px[1]} px")
        if not camera.has_distortion:
            return grey
        key = (camera.camera_matrix_px.tobytes(), camera.dist_coeffs.tobytes(), camera.image_size_px)
        if key != self._key:
            self._maps = camera.undistortion_maps()
            self._key = key
        assert self._maps is not None
        return np.asarray(cv2.remap(grey, self._maps[0], self._maps[1], cv2.INTER_LINEAR), dtype=np.uint8)
