"""Eye-in-hand calibration (AX = XB) with ``cv2.calibrateHandEye`` and a ground-truth-free check.

Inputs per view i: ``flange2base_i`` (robot) and ``board2camera_i`` (chessboard PnP). The
unknown is ``camera2flange`` (X). The board is fixed in the base frame, so every view implies
``board2base_i = flange2base_i @ X @ board2camera_i``; with a correct X these coincide. The
*spread* of the implied board poses (RMS distance from their mean: translation mm, rotation
degrees) measures the calibration (and the data) without knowing the truth.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.errors import CalibrationError, InvalidInput
from perception.geometry import (
    as_transform,
    invert_transform,
    matrix_from_rotation_translation,
    mean_rotation,
    rotation_angle_deg,
)

FloatArray = NDArray[np.float64]

HAND_EYE_METHODS: dict[str, int] = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
}


@dataclass(frozen=True)
class BoardSpread:
    """Spread of the implied board poses in the base frame.

    Attributes:
        board2base: mean implied board pose, 4x4, metres.
        translation_rms_mm / rotation_rms_deg: RMS deviation from the mean.
        translation_max_mm / rotation_max_deg: largest deviation.
    """

    board2base: FloatArray
    translation_rms_mm: float
    rotation_rms_deg: float
    translation_max_mm: float
    rotation_max_deg: float


@dataclass(frozen=True)
class HandEyeResult:
    """One method's ``camera2flange`` (4x4, metres) and the board spread it implies."""

    method: str
    camera2flange: FloatArray
    spread: BoardSpread


def board_spread(flange2base: Sequence[ArrayLike], board2camera: Sequence[ArrayLike],
                 camera2flange: ArrayLike) -> BoardSpread:
    """Spread of ``flange2base_i @ camera2flange @ board2camera_i`` over the views."""
    mount = np.asarray(camera2flange)
    implied = np.array([np.asarray(f) @ mount @ np.asarray(b) for f, b in zip(flange2base, board2camera)])
    mean_r = mean_rotation(implied[:, :3, :3])
    mean_t = implied[:, :3, 3].mean(axis=0)
    translation_mm = np.linalg.norm(implied[:, :3, 3] - mean_t, axis=1) * 1000.0
    rotation_deg = np.array([rotation_angle_deg(mean_r.T @ pose[:3, :3]) for pose in implied])
    return BoardSpread(
        matrix_from_rotation_translation(mean_r, mean_t),
        float(np.sqrt(np.mean(translation_mm**2))), float(np.sqrt(np.mean(rotation_deg**2))),
        float(translation_mm.max()), float(rotation_deg.max()),
    )


def check_motion(flange2base: Sequence[FloatArray], min_rotation_deg: float = 5.0) -> None:
    """Refuse pose sets that cannot determine X: too few, too little rotation, one rotation axis.

    Raises:
        CalibrationError: with the measured figure.
    """
    if len(flange2base) < 3:
        raise CalibrationError(f"hand-eye calibration needs at least 3 robot poses, got {len(flange2base)}")
    axes, angles = [], []
    for first, second in itertools.pairwise(flange2base):
        relative = invert_transform(first) @ second
        angle = rotation_angle_deg(relative[:3, :3])
        angles.append(angle)
        if angle > 1e-3:
            rotvec = cv2.Rodrigues(relative[:3, :3])[0].reshape(3)
            axes.append(rotvec / np.linalg.norm(rotvec))
    if max(angles) < min_rotation_deg:
        raise CalibrationError(
            f"the robot poses rotate at most {max(angles):.2f} deg between views; need rotations of at least "
            f"{min_rotation_deg:g} deg about two different axes to determine camera2flange"
        )
    if len(axes) < 2 or np.linalg.svd(np.array(axes), compute_uv=False)[1] < 0.1:
        raise CalibrationError("all robot motions rotate about (nearly) one axis; vary the rotation axis between views")


def calibrate_hand_eye(flange2base: Sequence[ArrayLike], board2camera: Sequence[ArrayLike],
                       method: str = "tsai") -> HandEyeResult:
    """``camera2flange`` by one of :data:`HAND_EYE_METHODS`.

    Args:
        flange2base: robot flange pose per view, 4x4, metres.
        board2camera: board pose per view from the same images, 4x4, metres.
        method: ``tsai`` | ``park`` | ``horaud`` | ``daniilidis`` | ``andreff``.

    Raises:
        InvalidInput: unknown method or mismatched list lengths.
        CalibrationError: degenerate motion or a failed solve.
    """
    key = method.lower()
    if key not in HAND_EYE_METHODS:
        raise InvalidInput(f"hand-eye method: expected one of {', '.join(HAND_EYE_METHODS)} or 'all', got {method!r}")
    if len(flange2base) != len(board2camera):
        raise InvalidInput(f"{len(flange2base)} robot poses but {len(board2camera)} board poses")
    robot = [as_transform(pose, f"flange2base[{i}]", tol=1e-5) for i, pose in enumerate(flange2base)]
    boards = [as_transform(pose, f"board2camera[{i}]", tol=1e-5) for i, pose in enumerate(board2camera)]
    check_motion(robot)
    try:
        rotation, translation = cv2.calibrateHandEye(
            [pose[:3, :3] for pose in robot], [pose[:3, 3].reshape(3, 1) for pose in robot],
            [pose[:3, :3] for pose in boards], [pose[:3, 3].reshape(3, 1) for pose in boards],
            method=HAND_EYE_METHODS[key],
        )
    except cv2.error as error:
        raise CalibrationError(f"calibrateHandEye ({key}) failed: {error}") from error
    camera2flange = matrix_from_rotation_translation(rotation, np.asarray(translation).reshape(3))
    if not np.all(np.isfinite(camera2flange)):
        raise CalibrationError(f"calibrateHandEye ({key}) returned non-finite values")
    # re-orthonormalise (Andreff's linear solution is only approximately a rotation)
    u, _, vt = np.linalg.svd(camera2flange[:3, :3])
    camera2flange[:3, :3] = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
    return HandEyeResult(key, camera2flange, board_spread(robot, boards, camera2flange))


def calibrate_hand_eye_methods(flange2base: Sequence[ArrayLike], board2camera: Sequence[ArrayLike],
                               methods: Sequence[str] | str = "all") -> dict[str, HandEyeResult]:
    """Several methods at once (``"all"``: every method); keyed by method name."""
    names = list(HAND_EYE_METHODS) if methods == "all" else [methods] if isinstance(methods, str) else list(methods)
    return {name.lower(): calibrate_hand_eye(flange2base, board2camera, name) for name in names}


def best_result(results: dict[str, HandEyeResult]) -> HandEyeResult:
    """The result with the smallest board spread (translation RMS, then rotation RMS)."""
    return min(results.values(), key=lambda r: (r.spread.translation_rms_mm, r.spread.rotation_rms_deg))
