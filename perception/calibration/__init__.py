"""Camera intrinsics and eye-in-hand calibration from chessboard views, and their files."""

from perception.calibration.chessboard import Chessboard, find_corners
from perception.calibration.eye_in_hand import EyeInHandCalibration, board_poses, calibrate_eye_in_hand
from perception.calibration.files import load_hand_eye, load_intrinsics, save_hand_eye, save_intrinsics
from perception.calibration.handeye import (
    HAND_EYE_METHODS,
    BoardSpread,
    HandEyeResult,
    best_result,
    board_spread,
    calibrate_hand_eye,
    calibrate_hand_eye_methods,
)
from perception.calibration.intrinsics import CameraCalibration, calibrate_camera
from perception.calibration.poses import load_robot_poses, save_robot_poses

__all__ = [
    "HAND_EYE_METHODS",
    "BoardSpread",
    "CameraCalibration",
    "Chessboard",
    "EyeInHandCalibration",
    "HandEyeResult",
    "best_result",
    "board_poses",
    "board_spread",
    "calibrate_camera",
    "calibrate_eye_in_hand",
    "calibrate_hand_eye",
    "calibrate_hand_eye_methods",
    "find_corners",
    "load_hand_eye",
    "load_intrinsics",
    "load_robot_poses",
    "save_hand_eye",
    "save_intrinsics",
    "save_robot_poses",
]
