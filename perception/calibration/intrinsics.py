"""Camera intrinsics from chessboard views (``cv2.calibrateCamera``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.calibration.chessboard import Chessboard, locate_board
from perception.camera import CameraIntrinsics
from perception.errors import BoardNotFound, CalibrationError
from perception.geometry import matrix_from_rotvec_translation

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BoardView:
    """The board found in one image: its corners (N, 2) px and a name for messages."""

    name: str
    corners_px: FloatArray


@dataclass(frozen=True)
class CameraCalibration:
    """Result of :func:`calibrate_camera`.

    Attributes:
        intrinsics: K, distortion (5 terms), image size, RMS reprojection error (px).
        board2camera: per used view, the board pose, 4x4, metres.
        per_view_rms_px: per used view, RMS reprojection error, px.
        used: names of the views used, in order.
        rejected: names of the images where the board was not found.
        reasons: per rejected image, why (``name: reason``).
    """

    intrinsics: CameraIntrinsics
    board2camera: list[FloatArray]
    per_view_rms_px: list[float]
    used: list[str]
    rejected: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)


def detect_board_views(images: Sequence[NDArray], names: Sequence[str], board: Chessboard
                       ) -> tuple[list[BoardView], list[str], list[str]]:
    """Find the board in each image; returns (views found, names without it, ``name: reason``)."""
    views, rejected, reasons = [], [], []
    for image, name in zip(images, names):
        corners, reason = locate_board(image, board)
        if corners is None:
            rejected.append(name)
            reasons.append(f"{name}: {reason}")
        else:
            views.append(BoardView(name, corners))
    return views, rejected, reasons


def too_few_views_error(board: Chessboard, found: int, total: int, min_views: int,
                        reasons: Sequence[str]) -> CalibrationError:
    """The error for a calibration with too few usable views, with the most common reason."""
    columns, rows = board.inner_corners
    message = f"the {columns}x{rows} board was found in {found} of {total} images, need {min_views}"
    larger = [reason for reason in reasons if "larger than" in reason]
    if larger:
        message += f"; {len(larger)} image(s) show a larger board ({larger[0].split(': ', 1)[1]}): check the board size"
    elif reasons:
        message += f" (e.g. {reasons[0]})"
    return BoardNotFound(message) if found == 0 else CalibrationError(message)


def calibrate_camera(
    images: Sequence[NDArray],
    board: Chessboard,
    names: Sequence[str] | None = None,
    min_views: int = 5,
) -> CameraCalibration:
    """Intrinsics (pinhole + 5 distortion terms) from views of a chessboard.

    Raises:
        CalibrationError: fewer than ``min_views`` images show the whole board, or the images
            differ in size.
    """
    names = list(names) if names is not None else [f"image {i}" for i in range(len(images))]
    sizes = {(int(image.shape[1]), int(image.shape[0])) for image in images}
    if len(sizes) > 1:
        raise CalibrationError(f"images differ in size: {sorted(sizes)}")
    if not sizes:
        raise CalibrationError("no images given")
    image_size = sizes.pop()
    views, rejected, reasons = detect_board_views(images, names, board)
    if len(views) < min_views:
        raise too_few_views_error(board, len(views), len(images), min_views, reasons)
    return calibrate_from_views(views, board, image_size, rejected, reasons)


def calibrate_from_views(views: Sequence[BoardView], board: Chessboard, image_size_px: tuple[int, int],
                         rejected: Sequence[str] = (), reasons: Sequence[str] = ()) -> CameraCalibration:
    """:func:`calibrate_camera` on already detected corners."""
    object_points = [board.object_points_m().astype(np.float32)] * len(views)
    image_points = [view.corners_px.astype(np.float32).reshape(-1, 1, 2) for view in views]
    rms, camera_matrix, dist, rvecs, tvecs = cv2.calibrateCamera(object_points, image_points, image_size_px, None, None)
    if not np.isfinite(rms):
        raise CalibrationError("calibrateCamera did not converge (non-finite RMS)")
    per_view = []
    for points, view, rvec, tvec in zip(object_points, views, rvecs, tvecs):
        projected, _ = cv2.projectPoints(points, rvec, tvec, camera_matrix, dist)
        per_view.append(float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - view.corners_px) ** 2, axis=1)))))
    intrinsics = CameraIntrinsics(np.asarray(camera_matrix, dtype=np.float64),
                                  np.asarray(dist, dtype=np.float64).reshape(-1), image_size_px, float(rms))
    poses = [matrix_from_rotvec_translation(rvec.reshape(3), tvec.reshape(3)) for rvec, tvec in zip(rvecs, tvecs)]
    return CameraCalibration(intrinsics, poses, per_view, [view.name for view in views], list(rejected), list(reasons))
