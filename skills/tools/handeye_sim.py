"""Eye-in-hand calibration data from the simulated cell: move the arm to N poses around the
chessboard fixed in the cell, capture one image at each, read the flange pose.

The poses look at the board centre from 0.22-0.32 m with the viewing direction tilted up to
~25 deg and the camera rolled up to +-30 deg (rotation about varied axes is what Tsai's method
needs). They are planned with the nominal (CAD) camera mount, then the true, possibly
randomized mount is what the images see - as with a real robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from hardware.errors import HardwareError
from hardware.interface import MotionStatus, SafetyLimits
from hardware.sim import CellConfig, ChargingCell
from hardware.transforms import invert, pose_from_pos_rpy

FloatArray = NDArray[np.float64]


@dataclass
class SimViews:
    """Images and flange poses for :func:`perception.calibration.eye_in_hand.calibrate_eye_in_hand`.

    Attributes:
        images: BGR uint8 frames; names: ``pose_00`` ...; flange2base: 4x4 per image, metres.
        camera2flange_true: the cell's true mount (for reporting the error only).
        board_inner_corners / board_square_mm: the board in the cell.
    """

    images: list[NDArray[np.uint8]]
    names: list[str]
    flange2base: list[FloatArray]
    camera2flange_true: FloatArray
    board_inner_corners: tuple[int, int]
    board_square_mm: float


def _look_at(eye: FloatArray, target: FloatArray, roll_rad: float) -> FloatArray:
    """camera2base with the optical z axis from ``eye`` to ``target``, rolled about it."""
    z = target - eye
    z /= np.linalg.norm(z)
    down = np.array([0.0, 0.0, -1.0])
    x = np.cross(down, z)
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    rot = np.column_stack([x, y, z]) @ Rotation.from_rotvec([0.0, 0.0, roll_rad]).as_matrix()
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rot, eye
    return out


def camera_poses(board2base: FloatArray, board_size_m: tuple[float, float], count: int, seed: int) -> list[FloatArray]:
    """``count`` camera2base poses viewing the board centre, seeded."""
    rng = np.random.default_rng(seed)
    centre = board2base[:3, :3] @ np.array([board_size_m[0] / 2, board_size_m[1] / 2, 0.0]) + board2base[:3, 3]
    outward = -board2base[:3, 2]  # the board's z points into it
    poses = []
    for _ in range(count):
        distance = rng.uniform(0.22, 0.32)
        tilt = np.radians(rng.uniform(10.0, 35.0))
        azimuth = rng.uniform(0.0, 2 * np.pi)
        # a direction within `tilt` of the outward normal
        helper = np.array([0.0, 0.0, 1.0]) if abs(outward[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        u = np.cross(outward, helper)
        u /= np.linalg.norm(u)
        v = np.cross(outward, u)
        direction = np.cos(tilt) * outward + np.sin(tilt) * (np.cos(azimuth) * u + np.sin(azimuth) * v)
        poses.append(_look_at(centre + distance * direction, centre, np.radians(rng.uniform(-45.0, 45.0))))
    return poses


def collect_sim_views(count: int = 20, seed: int = 0, config: CellConfig | None = None,
                      max_tries: int = 200) -> SimViews:
    """Drive the simulated arm to ``count`` reachable views of the cell's chessboard and capture
    them. Blocks (simulation; ~0.5 s wall per view). Raises HardwareError if too few poses
    are reachable."""
    base = config or CellConfig()
    cfg = base.model_copy(update={"chessboard": base.chessboard.model_copy(update={"enabled": True})})
    board = cfg.chessboard
    board2base = pose_from_pos_rpy(board.board2base.xyz_m, np.radians(board.board2base.rpy_deg))
    cols, rows = board.inner_corners
    size = ((cols - 1) * board.square_m, (rows - 1) * board.square_m)
    limits = SafetyLimits(max_joint_speed_radps=1.5)
    cam = cfg.camera.camera2flange
    camera2flange_nominal = pose_from_pos_rpy(cam.xyz_m, np.radians(cam.rpy_deg))
    images, names, flanges = [], [], []
    with ChargingCell(cfg, seed=seed, limits=limits) as cell:
        robot, kin = cell.robot, cell.kinematics
        for camera2base in camera_poses(board2base, size, max_tries, seed):
            if len(images) == count:
                break
            tcp2base = camera2base @ invert(camera2flange_nominal) @ robot.tcp2flange
            try:
                q = kin.ik(tcp2base, robot.state().q_rad).q_rad
                robot.move_joints(q, 1.0, 2.0)
            except HardwareError:
                continue  # unreachable or outside the limits: try the next view
            if cell.run_until_settled(timeout_s=20.0) is not MotionStatus.DONE:
                raise HardwareError(f"calibration move {len(images)} did not finish: {robot.state().motion.value}")
            cell.run(0.3)  # let the arm and the mount settle
            state = robot.state()
            images.append(cell.capture().image_rgb[:, :, ::-1].copy())
            names.append(f"pose_{len(images) - 1:02d}")
            flanges.append(state.tcp2base @ invert(robot.tcp2flange))
        camera2flange_true = cell.truth().camera2flange
    if len(images) < count:
        raise HardwareError(f"only {len(images)} of {count} calibration views were reachable in {max_tries} tries")
    return SimViews(images, names, flanges, camera2flange_true, (cols, rows), board.square_m * 1000)
