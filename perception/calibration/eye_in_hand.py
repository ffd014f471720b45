"""Eye-in-hand calibration from images and robot poses: board poses, every method, the spread."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.calibration.chessboard import Chessboard
from perception.calibration.handeye import HandEyeResult, best_result, calibrate_hand_eye_methods
from perception.calibration.intrinsics import BoardView, calibrate_from_views, detect_board_views, too_few_views_error
from perception.camera import CameraIntrinsics
from perception.errors import CalibrationError, InvalidInput
from perception.geometry import matrix_from_rotvec_translation

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EyeInHandCalibration:
    """Result of :func:`calibrate_eye_in_hand`.

    Attributes:
        intrinsics: the camera model used (given, or estimated from the same images).
        intrinsics_estimated: True when ``intrinsics`` were estimated here.
        results: per method, ``camera2flange`` and the board spread.
        chosen: the requested method's result, or with ``"all"`` the smallest spread.
        board2camera: board pose per used view, 4x4, metres.
        used / rejected: image names used / without a detected board.
        reasons: per rejected image, ``name: reason``.
    """

    intrinsics: CameraIntrinsics
    intrinsics_estimated: bool
    results: dict[str, HandEyeResult]
    chosen: HandEyeResult
    board2camera: list[FloatArray]
    used: list[str]
    rejected: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)


def board_poses(views: Sequence[BoardView], board: Chessboard, intrinsics: CameraIntrinsics) -> list[FloatArray]:
    """``board2camera`` per view: IPPE on the corners, then Levenberg-Marquardt; 4x4, metres."""
    poses = []
    points = board.object_points_m()
    for view in views:
        ok, rvec, tvec = cv2.solvePnP(points, view.corners_px, intrinsics.camera_matrix_px, intrinsics.dist_coeffs,
                                      flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            raise CalibrationError(f"{view.name}: no board pose from its corners")
        rvec, tvec = cv2.solvePnPRefineLM(points, view.corners_px, intrinsics.camera_matrix_px, intrinsics.dist_coeffs,
                                          rvec, tvec)
        poses.append(matrix_from_rotvec_translation(rvec.reshape(3), tvec.reshape(3)))
    return poses


def view_rms_px(views: Sequence[BoardView], poses: Sequence[FloatArray], board: Chessboard,
                intrinsics: CameraIntrinsics) -> list[float]:
    """Per view, the RMS distance (px) between the detected corners and the board projected
    with its pose ``board2camera`` (4x4, m)."""
    points = board.object_points_m()
    out = []
    for view, pose in zip(views, poses):
        rvec, _ = cv2.Rodrigues(pose[:3, :3])
        projected, _ = cv2.projectPoints(points, rvec, pose[:3, 3], intrinsics.camera_matrix_px, intrinsics.dist_coeffs)
        residuals = projected.reshape(-1, 2) - view.corners_px.reshape(-1, 2)
        out.append(float(np.sqrt(np.mean(np.sum(residuals**2, axis=1)))))
    return out


def calibrate_eye_in_hand(
    images: Sequence[NDArray],
    names: Sequence[str],
    flange2base: Sequence[ArrayLike],
    board: Chessboard,
    intrinsics: CameraIntrinsics | None = None,
    methods: str | Sequence[str] = "all",
    min_views: int = 5,
    max_view_rms_px: float = 1.0,
    outlier_factor: float = 5.0,
) -> EyeInHandCalibration:
    """``camera2flange`` from chessboard images taken at known flange poses.

    Args:
        images: one image per robot pose (grey or BGR uint8).
        names: image names, for messages and the result.
        flange2base: robot flange pose per image, 4x4, metres.
        board: the chessboard (fixed in the base frame during the run).
        intrinsics: the camera model; None estimates it from the same images.
        methods: one method name or ``"all"``.
        max_view_rms_px, outlier_factor: a view whose board reprojection RMS exceeds both
            ``max_view_rms_px`` and ``outlier_factor`` x the median view's is left out (with a
            reason): its corners were disturbed (part of the board hidden, glare, a grid found
            in the wrong place), and one such view ruined a simulated calibration (13 deg).
            With estimated intrinsics they are estimated again without it.

    Raises:
        InvalidInput: lengths differ. CalibrationError: too few usable views, degenerate motion.
    """
    if not (len(images) == len(names) == len(flange2base)):
        raise InvalidInput(f"{len(images)} images, {len(names)} names and {len(flange2base)} robot poses; "
                           "need one pose per image")
    views, rejected, reasons = detect_board_views(images, names, board)
    if len(views) < min_views:
        raise too_few_views_error(board, len(views), len(images), min_views, reasons)
    estimated = intrinsics is None
    sizes = {(int(image.shape[1]), int(image.shape[0])) for image in images}
    if estimated and len(sizes) != 1:
        raise CalibrationError(f"images differ in size: {sorted(sizes)}")
    given = intrinsics

    def camera_model(used: Sequence[BoardView]) -> CameraIntrinsics:
        if given is not None:
            return given
        return calibrate_from_views(used, board, next(iter(sizes)), rejected, reasons).intrinsics

    intrinsics = camera_model(views)
    boards = board_poses(views, board, intrinsics)
    rms = view_rms_px(views, boards, board, intrinsics)
    limit = max(max_view_rms_px, outlier_factor * float(np.median(rms)))
    if max(rms) > limit:
        for view, value in zip(views, rms):
            if value > limit:
                rejected.append(view.name)
                reasons.append(f"{view.name}: board reprojection RMS {value:.2f} px > {limit:.2f} px "
                               f"(corners disturbed: board partly hidden, glare, or a wrong grid)")
        views = [view for view, value in zip(views, rms) if value <= limit]
        if len(views) < min_views:
            raise too_few_views_error(board, len(views), len(images), min_views, reasons)
        intrinsics = camera_model(views)
        boards = board_poses(views, board, intrinsics)
    robot = [np.asarray(pose, dtype=np.float64) for pose, name in zip(flange2base, names) if name not in rejected]
    results = calibrate_hand_eye_methods(robot, boards, methods)
    chosen = best_result(results) if (methods == "all" or len(results) > 1) else next(iter(results.values()))
    return EyeInHandCalibration(intrinsics, estimated, results, chosen, boards, [v.name for v in views], rejected,
                                reasons)
