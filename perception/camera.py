"""Pinhole camera intrinsics (OpenCV model) shared by detectors, calibration and synthesis.

Pixel coordinates follow OpenCV: the centre of the top-left pixel is (0, 0), x to the right,
y down. The camera frame is OpenCV's optical frame: z forward, x right, y down, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.errors import InvalidInput

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Intrinsics of one camera.

    Attributes:
        camera_matrix_px: K, shape (3, 3), pixels (fx, fy, cx, cy).
        dist_coeffs: OpenCV distortion coefficients (k1, k2, p1, p2[, k3, ...]), shape (N,),
            N in {4, 5, 8, 12, 14}; dimensionless.
        image_size_px: (width, height) in pixels of the images the calibration applies to.
        rms_px: RMS reprojection error of the calibration that produced them, px (None when
            the intrinsics were not estimated, e.g. a synthetic camera).
    """

    camera_matrix_px: FloatArray
    dist_coeffs: FloatArray
    image_size_px: tuple[int, int]
    rms_px: float | None = None

    def __post_init__(self) -> None:
        matrix = np.array(self.camera_matrix_px, dtype=np.float64)
        if matrix.shape != (3, 3):
            raise InvalidInput(f"camera_matrix_px: expected shape (3, 3), got {matrix.shape}")
        if not (matrix[0, 0] > 0 and matrix[1, 1] > 0 and np.allclose(matrix[2], [0, 0, 1])):
            raise InvalidInput(
                "camera_matrix_px: expected [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0,"
                f" got {matrix.tolist()}"
            )
        dist = np.array(self.dist_coeffs, dtype=np.float64).reshape(-1)
        if dist.size not in (0, 4, 5, 8, 12, 14):
            raise InvalidInput(f"dist_coeffs: expected 0, 4, 5, 8, 12 or 14 values, got {dist.size}")
        width, height = (int(v) for v in self.image_size_px)
        if width <= 0 or height <= 0:
            raise InvalidInput(f"image_size_px: expected positive (width, height), got {self.image_size_px}")
        object.__setattr__(self, "camera_matrix_px", matrix)
        object.__setattr__(self, "dist_coeffs", dist if dist.size else np.zeros(5))
        object.__setattr__(self, "image_size_px", (width, height))

    @classmethod
    def pinhole(cls, focal_px: float, image_size_px: tuple[int, int] = (640, 480)) -> CameraIntrinsics:
        """An ideal camera: fx = fy = ``focal_px``, principal point at the image centre, no distortion."""
        width, height = image_size_px
        matrix = np.array([[focal_px, 0.0, (width - 1) / 2.0], [0.0, focal_px, (height - 1) / 2.0], [0, 0, 1.0]])
        return cls(matrix, np.zeros(5), (width, height))

    @property
    def has_distortion(self) -> bool:
        """True when any distortion coefficient is non-zero."""
        return bool(np.any(self.dist_coeffs != 0.0))

    def project(self, points_camera_m: ArrayLike) -> FloatArray:
        """Project points in the camera frame (m, shape (N, 3), z > 0) to pixels, shape (N, 2)."""
        points = np.asarray(points_camera_m, dtype=np.float64).reshape(-1, 3)
        pixels, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), self.camera_matrix_px, self.dist_coeffs)
        return np.asarray(pixels, dtype=np.float64).reshape(-1, 2)

    def undistort_pixels(self, pixels: ArrayLike) -> FloatArray:
        """Remove lens distortion from pixel coordinates (shape (N, 2)); returns ideal pixels (N, 2)."""
        points = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if not self.has_distortion:
            return points.reshape(-1, 2).copy()
        ideal = cv2.undistortPoints(points, self.camera_matrix_px, self.dist_coeffs, P=self.camera_matrix_px)
        return np.asarray(ideal, dtype=np.float64).reshape(-1, 2)

    def distort_pixels(self, ideal_px: ArrayLike) -> FloatArray:
        """Inverse of :meth:`undistort_pixels`: ideal pixels (N, 2) -> image pixels (N, 2)."""
        points = np.asarray(ideal_px, dtype=np.float64).reshape(-1, 2)
        if not self.has_distortion:
            return points.copy()
        rays = np.linalg.solve(self.camera_matrix_px, np.column_stack([points, np.ones(len(points))]).T).T
        return self.project(rays)

    def undistortion_maps(self) -> tuple[NDArray, NDArray]:
        """Remap tables producing the ideal image (same K, no distortion) from a raw image."""
        return cv2.initUndistortRectifyMap(self.camera_matrix_px, self.dist_coeffs, None, self.camera_matrix_px,
                                           self.image_size_px, cv2.CV_16SC2)
