"""Synthetic eye-in-hand data with known ground truth: a fixed chessboard seen by a wrist camera.

Robot poses look at the board centre from random directions within ``max_view_angle_deg`` of
its normal, ``distance_m`` away, rolled about the optical axis by up to ``max_roll_deg`` (varied
rotation axes are what makes AX = XB well conditioned); corners are projected through an ideal camera
with Gaussian noise; the recorded flange poses get Gaussian noise (per axis: ``robot_noise_mm``
on the translation, ``robot_noise_deg`` on the rotation vector).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from perception.calibration.chessboard import Chessboard
from perception.camera import CameraIntrinsics
from perception.geometry import invert_transform, matrix_from_rotation_translation, matrix_from_rotvec_translation

FloatArray = NDArray[np.float64]

#: the paper's result (eq. 7): a near 180-degree turn about z, translation (44.9, 91.5, 169.9) mm
PAPER_CAMERA2FLANGE = np.array([
    [-0.99464, -0.06038, -0.08394, 0.04486],
    [0.06751, -0.99411, -0.08474, 0.09152],
    [-0.07833, -0.08995, 0.99286, 0.16993],
    [0.0, 0.0, 0.0, 1.0],
])


def paper_camera2flange() -> FloatArray:
    """:data:`PAPER_CAMERA2FLANGE` with its (rounded) rotation made exactly orthonormal."""
    matrix = PAPER_CAMERA2FLANGE.copy()
    u, _, vt = np.linalg.svd(matrix[:3, :3])
    matrix[:3, :3] = u @ vt
    return matrix


@dataclass(frozen=True)
class HandEyeScene:
    """Ground truth and measurements of one synthetic calibration run.

    Attributes:
        camera2flange: the true hand-eye transform, 4x4, metres.
        board2base: the true board pose, 4x4, metres.
        flange2base_true / flange2base: true and recorded (noisy) robot poses, 4x4 each.
        corners_px: noisy board corners per view, shape (N, 2) each.
    """

    camera2flange: FloatArray
    board2base: FloatArray
    flange2base_true: list[FloatArray]
    flange2base: list[FloatArray]
    corners_px: list[FloatArray]


def synthetic_hand_eye_scene(
    board: Chessboard,
    camera: CameraIntrinsics,
    camera2flange: FloatArray | None = None,
    poses: int = 20,
    corner_noise_px: float = 0.5,
    robot_noise_mm: float = 0.1,
    robot_noise_deg: float = 0.02,
    max_view_angle_deg: float = 45.0,
    max_roll_deg: float = 90.0,
    distance_m: tuple[float, float] = (0.25, 0.4),
    seed: int = 0,
) -> HandEyeScene:
    """Draw ``poses`` views with the whole board inside the image."""
    rng = np.random.default_rng(seed)
    truth = paper_camera2flange() if camera2flange is None else np.asarray(camera2flange, dtype=np.float64)
    # board on a table in front of the robot, facing up (board z into the table: -z of base)
    board2base = matrix_from_rotation_translation(np.diag([1.0, -1.0, -1.0]), [0.45, 0.1, 0.02])
    points = board.object_points_m()
    centre_board = points.mean(axis=0)
    flange_true: list[FloatArray] = []
    flange_noisy: list[FloatArray] = []
    corners: list[FloatArray] = []
    width, height = camera.image_size_px
    while len(flange_true) < poses:
        direction = Rotation.from_rotvec(_random_tilt(rng, max_view_angle_deg)).apply([0.0, 0.0, -1.0])
        distance = rng.uniform(*distance_m)
        camera_position_board = centre_board + direction * distance
        z_axis = (centre_board - camera_position_board) / distance
        x_seed = np.array([1.0, 0.0, 0.0]) - z_axis * z_axis[0]
        x_axis = x_seed / np.linalg.norm(x_seed)
        rotation = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
        roll = Rotation.from_rotvec(z_axis * np.radians(rng.uniform(-max_roll_deg, max_roll_deg))).as_matrix()
        camera2board = matrix_from_rotation_translation(roll @ rotation, camera_position_board)
        board2camera = invert_transform(camera2board)
        pixels = camera.project(points @ board2camera[:3, :3].T + board2camera[:3, 3])
        if pixels.min() < 10 or pixels[:, 0].max() > width - 10 or pixels[:, 1].max() > height - 10:
            continue
        flange2base = board2base @ camera2board @ invert_transform(truth)
        noise = matrix_from_rotvec_translation(rng.normal(0.0, np.radians(robot_noise_deg), 3),
                                               rng.normal(0.0, robot_noise_mm / 1000.0, 3))
        flange_true.append(flange2base)
        flange_noisy.append(flange2base @ noise)
        corners.append(pixels + rng.normal(0.0, corner_noise_px, pixels.shape))
    return HandEyeScene(truth, board2base, flange_true, flange_noisy, corners)


def _random_tilt(rng: np.random.Generator, max_angle_deg: float) -> FloatArray:
    """A rotation vector tilting about a random horizontal axis by up to ``max_angle_deg``."""
    heading = rng.uniform(0.0, 2.0 * np.pi)
    angle = np.radians(max_angle_deg) * np.sqrt(rng.uniform(0.0, 1.0))
    return np.array([np.cos(heading), np.sin(heading), 0.0]) * angle


def chessboard_image(board: Chessboard, px_per_square: int = 40) -> NDArray[np.uint8]:
    """The board as printed: (columns + 1) x (rows + 1) squares, the top-left one black, and a
    white margin of one square. Grey uint8. Its first inner corner (the board origin) is at
    pixel-edge coordinates (2, 2) squares from the image's top-left corner."""
    columns, rows = board.inner_corners[0] + 1, board.inner_corners[1] + 1
    pattern = (np.add.outer(np.arange(rows), np.arange(columns)) % 2 == 1).astype(np.uint8) * 255
    pattern = np.kron(pattern, np.ones((px_per_square, px_per_square), dtype=np.uint8))
    return np.pad(pattern, px_per_square, constant_values=255)


def render_board_view(
    board: Chessboard, board2camera: FloatArray, camera: CameraIntrinsics, noise_sigma: float = 2.0,
    blur_sigma_px: float = 0.5, seed: int = 0, px_per_square: int = 40,
) -> NDArray[np.uint8]:
    """An image of the printed board at ``board2camera`` (4x4, metres) on a grey background."""
    from perception.tag.synthetic import render_tag_view  # tag rendering is the same warp

    printed = chessboard_image(board, px_per_square)
    square_m = board.square_mm / 1000.0
    sheet2board = matrix_from_rotvec_translation(np.zeros(3), [-2 * square_m, -2 * square_m, 0.0])
    size_mm = (printed.shape[1] / px_per_square * board.square_mm, printed.shape[0] / px_per_square * board.square_mm)
    rng = np.random.default_rng(seed)
    view = render_tag_view(printed, board2camera @ sheet2board, camera, size_mm, None, blur_sigma_px, noise_sigma, rng)
    return view.image
