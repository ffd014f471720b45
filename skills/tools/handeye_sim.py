"""Eye-in-hand calibration data from the simulated cell: move the arm to N poses around the
chessboard fixed in the cell, capture one image at each, read the flange pose.

The poses look at the board centre from 0.22-0.32 m with the viewing direction tilted 10-35
deg from the board normal (random azimuth) and the camera rolled up to +-45 deg (rotation
about varied axes is what Tsai's method needs). They are planned with the nominal (CAD)
camera mount, then the true, possibly randomized mount is what the images see - as with a
real robot.

Moves are planned, not just commanded: the IK solution nearest the current joints (seeded
from the current, the previous and the start joints, wrist turns wrapped by 2 pi) is taken,
and the straight joint-space path to it is sampled and refused when any joint would turn by
more than ``max_joint_step_rad`` or a point of the arm, camera or plug would come within
``clearance_m`` of the car's face plane (the nominal port frame's z = 0 plane: the panel
and the housing face lie behind it). A refused view is skipped and the next candidate tried.
Without this a wrist flip swept the plug into the car panel (seed 4: a 150 N protective
stop). Should a move still end in a protective stop, the arm is reset, returned to the last
view and that candidate skipped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from hardware.errors import HardwareError
from hardware.interface import MotionStatus, SafetyLimits
from hardware.kinematics import Ur5Kinematics
from hardware.sim import CellConfig, ChargingCell
from hardware.sim.randomize import port2base_from
from hardware.transforms import invert, pose_from_pos_rpy

FloatArray = NDArray[np.float64]

#: arm links whose origins (and the segments between them) are checked against the car
ARM_CHAIN = ("forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link")


@dataclass(frozen=True)
class ViewSettings:
    """How calibration views are drawn and moved to (metres, degrees, radians)."""

    distance_m: tuple[float, float] = (0.22, 0.32)
    tilt_deg: tuple[float, float] = (10.0, 35.0)
    roll_deg: float = 45.0
    clearance_m: float = 0.05
    max_joint_step_rad: float = 2.0
    path_samples: int = 24
    joint_speed_radps: float = 1.0
    joint_accel_radps2: float = 2.0
    settle_s: float = 0.3


@dataclass
class SimViews:
    """Images and flange poses for :func:`perception.calibration.eye_in_hand.calibrate_eye_in_hand`.

    Attributes:
        images: BGR uint8 frames; names: ``pose_00`` ...; flange2base: 4x4 per image, metres.
        camera_matrix_px: K (3, 3) the simulated camera reports (what a calibrated camera
            would); dist_coeffs: (5,); image_size_px: (width, height).
        camera2flange_true: the cell's true mount (for reporting the error only).
        board_inner_corners / board_square_mm: the board in the cell.
        skipped: one line per candidate view skipped (unreachable, unsafe path, stop).
    """

    images: list[NDArray[np.uint8]]
    names: list[str]
    flange2base: list[FloatArray]
    camera_matrix_px: FloatArray
    dist_coeffs: FloatArray
    image_size_px: tuple[int, int]
    camera2flange_true: FloatArray
    board_inner_corners: tuple[int, int]
    board_square_mm: float
    skipped: list[str] = field(default_factory=list)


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


def camera_poses(board2base: FloatArray, board_size_m: tuple[float, float], count: int, seed: int,
                 settings: ViewSettings = ViewSettings()) -> list[FloatArray]:
    """``count`` camera2base poses (4, 4) viewing the board centre, seeded.

    ``board_size_m``: extent of the inner-corner grid (x, y), metres."""
    rng = np.random.default_rng(seed)
    centre = board2base[:3, :3] @ np.array([board_size_m[0] / 2, board_size_m[1] / 2, 0.0]) + board2base[:3, 3]
    outward = -board2base[:3, 2]  # the board's z points into it
    helper = np.array([0.0, 0.0, 1.0]) if abs(outward[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(outward, helper)
    u /= np.linalg.norm(u)
    v = np.cross(outward, u)
    poses = []
    for _ in range(count):
        distance = rng.uniform(*settings.distance_m)
        tilt = np.radians(rng.uniform(*settings.tilt_deg))
        azimuth = rng.uniform(0.0, 2 * np.pi)
        direction = np.cos(tilt) * outward + np.sin(tilt) * (np.cos(azimuth) * u + np.sin(azimuth) * v)
        roll = np.radians(rng.uniform(-settings.roll_deg, settings.roll_deg))
        poses.append(_look_at(centre + distance * direction, centre, roll))
    return poses


def body_points(kin: Ur5Kinematics, q_rad: FloatArray, camera2flange: FloatArray) -> FloatArray:
    """Points (N, 3) in ``base`` (m) along the forearm, wrist, camera and plug for joints ``q_rad``."""
    chain = [kin.link2base(q_rad, name)[:3, 3] for name in ARM_CHAIN]
    flange = kin.flange2base(q_rad)
    tcp = flange @ kin.tcp2flange
    chain += [flange[:3, 3], tcp[:3, 3]]
    points = [a + t * (b - a) for a, b in zip(chain[:-1], chain[1:]) for t in (0.0, 0.5)]
    points += [tcp[:3, 3], (flange @ camera2flange)[:3, 3]]
    return np.array(points)


def path_is_clear(kin: Ur5Kinematics, q0: FloatArray, q1: FloatArray, camera2flange: FloatArray,
                  face2base: FloatArray, clearance_m: float, samples: int) -> bool:
    """True when every :func:`body_points` along the straight joint path ``q0 -> q1`` stays
    ``clearance_m`` in front of the face plane (``face2base``'s z = 0 plane, z pointing into the car)."""
    base2face = invert(face2base)
    for u in np.linspace(0.0, 1.0, samples):
        points = body_points(kin, q0 + u * (q1 - q0), camera2flange)
        z = points @ base2face[2, :3] + base2face[2, 3]
        if np.max(z) > -clearance_m:
            return False
    return True


def _nearest_equivalent(q: FloatArray, q_ref: FloatArray, kin: Ur5Kinematics) -> FloatArray:
    """``q`` with each joint moved by whole turns toward ``q_ref``, within the joint limits."""
    out = q.copy()
    for i in range(len(q)):
        for candidate in (q[i] - 2 * np.pi, q[i] + 2 * np.pi):
            if kin.q_min_rad[i] <= candidate <= kin.q_max_rad[i] and abs(candidate - q_ref[i]) < abs(out[i] - q_ref[i]):
                out[i] = candidate
    return out


def plan_view(kin: Ur5Kinematics, q_now: FloatArray, tcp2base: FloatArray, seeds: list[FloatArray],
              camera2flange: FloatArray, face2base: FloatArray, settings: ViewSettings) -> tuple[FloatArray | None, str]:
    """Joints (6,) for ``tcp2base`` reachable from ``q_now`` by a safe straight joint path, or
    ``(None, reason)``."""
    solutions = []
    for seed in seeds:
        try:
            solutions.append(_nearest_equivalent(kin.ik(tcp2base, seed).q_rad, q_now, kin))
        except HardwareError:
            continue
    if not solutions:
        return None, "unreachable (no IK solution)"
    q = min(solutions, key=lambda s: float(np.max(np.abs(s - q_now))))
    step = float(np.max(np.abs(q - q_now)))
    if step > settings.max_joint_step_rad:
        return None, f"a joint would turn {step:.2f} rad > {settings.max_joint_step_rad:g} rad"
    if not path_is_clear(kin, q_now, q, camera2flange, face2base, settings.clearance_m, settings.path_samples):
        return None, f"the path comes within {settings.clearance_m * 1000:.0f} mm of the car"
    return q, ""


def collect_sim_views(count: int = 20, seed: int = 0, config: CellConfig | None = None,
                      max_tries: int = 200, settings: ViewSettings = ViewSettings()) -> SimViews:
    """Drive the simulated arm to ``count`` reachable views of the cell's chessboard and capture
    them (the board is switched on in a copy of ``config``). Blocks (simulation; ~0.25 s wall
    per view). Raises HardwareError if fewer than ``count`` of ``max_tries`` candidates can be
    reached safely."""
    base = config or CellConfig()
    cfg = base.model_copy(update={"chessboard": base.chessboard.model_copy(update={"enabled": True})})
    board = cfg.chessboard
    board2base = pose_from_pos_rpy(board.board2base.xyz_m, np.radians(board.board2base.rpy_deg))
    cols, rows = board.inner_corners
    size = ((cols - 1) * board.square_m, (rows - 1) * board.square_m)
    limits = SafetyLimits(max_joint_speed_radps=1.5)
    cam = cfg.camera.camera2flange
    camera2flange_nominal = pose_from_pos_rpy(cam.xyz_m, np.radians(cam.rpy_deg))
    port = cfg.port
    face2base = port2base_from(port.position_m, port.yaw_deg, port.tilt_deg, port.roll_deg)  # nominal: planning only
    images, names, flanges, skipped = [], [], [], []
    with ChargingCell(cfg, seed=seed, limits=limits) as cell:
        robot, kin = cell.robot, cell.kinematics
        q_start = robot.state().q_rad.copy()
        q_last = q_start
        for index, camera2base in enumerate(camera_poses(board2base, size, max_tries, seed, settings)):
            if len(images) == count:
                break
            tcp2base = camera2base @ invert(camera2flange_nominal) @ robot.tcp2flange
            q_now = robot.state().q_rad.copy()
            q, reason = plan_view(kin, q_now, tcp2base, [q_now, q_last, q_start], camera2flange_nominal, face2base, settings)
            if q is None:
                skipped.append(f"candidate {index}: {reason}")
                continue
            try:
                robot.move_joints(q, settings.joint_speed_radps, settings.joint_accel_radps2)
            except HardwareError as error:
                skipped.append(f"candidate {index}: refused by the robot: {error}")
                continue
            status = cell.run_until_settled(timeout_s=20.0)
            if status is not MotionStatus.DONE:
                skipped.append(f"candidate {index}: move ended {status.value} ({robot.engine.stop_reason})")
                _recover(cell, q_last, settings)
                continue
            cell.run(settings.settle_s)  # let the arm and the mount settle
            state = robot.state()
            frame = cell.capture()
            images.append(frame.image_rgb[:, :, ::-1].copy())
            names.append(f"pose_{len(images) - 1:02d}")
            flanges.append(state.tcp2base @ invert(robot.tcp2flange))
            q_last = state.q_rad.copy()
        camera2flange_true = cell.truth().camera2flange
        intrinsics = cell.intrinsics
    if len(images) < count:
        raise HardwareError(f"only {len(images)} of {count} calibration views could be reached safely in "
                            f"{max_tries} candidates (last skipped: {skipped[-1] if skipped else 'none'})")
    return SimViews(images, names, flanges, np.asarray(intrinsics.camera_matrix, float),
                    np.asarray(intrinsics.dist_coeffs, float), (intrinsics.width_px, intrinsics.height_px),
                    camera2flange_true, (cols, rows), board.square_m * 1000, skipped)


def _recover(cell: ChargingCell, q_back: FloatArray, settings: ViewSettings) -> None:
    """After a protective stop: reset it and return to the last good joints ``q_back``."""
    robot = cell.robot
    robot.reset_protective_stop()
    robot.move_joints(q_back, 0.3 * settings.joint_speed_radps, settings.joint_accel_radps2)
    status = cell.run_until_settled(timeout_s=30.0)
    if status is not MotionStatus.DONE:
        raise HardwareError(f"could not return to the last calibration view after a stop: {status.value} "
                            f"({robot.engine.stop_reason})")
