"""Eye-in-hand calibration data from the simulated cell: move the arm to N poses around the
chessboard fixed in the cell, capture one image at each, read the flange pose.

The poses look at the board centre from 0.22-0.32 m with the viewing direction tilted 15-40
deg from the board normal and the camera rolled up to +-60 deg, Latin-hypercube sampled
(rotation about varied axes is what Tsai's method needs). Over seeds 0-15 this gave Tsai
0.022 deg median / 0.038 deg worst against the true mount; the first version (independent
draws, tilt 10-35 deg, roll +-45 deg) reached 0.14 deg on seed 8. They are planned with the
nominal (CAD) camera mount, then the true, possibly randomized mount is what the images
see - as with a real robot.

Views are planned, not just commanded. The arm first goes to a hub view (square-on, 0.3 m);
for each candidate the IK solution nearest the current joints (seeded from the current, the
previous and the hub joints, turns wrapped by 2 pi) is taken, and the candidate is skipped
when a joint would turn more than ``max_joint_step_rad``, a point of the arm, camera or plug
on the straight joint path would come within ``clearance_m`` of the car's face plane (the
nominal port frame's z = 0 plane: the panel and the housing face lie behind it), the board
would not lie inside the image, or an arm link (spheres of ``link_radius_m`` along the
links) would come between the camera and the board. Without these checks a wrist flip swept
the plug into the car panel (seed 4: a 150 N protective stop) and, from a low view, the
upper arm hid a corner of the board, whose corners then came out 4 px RMS off and the
calibration 13 deg off. Should a move still end in a protective stop, the arm is reset,
returned to the last view and that candidate skipped.
"""

from __future__ import annotations

import itertools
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

#: the UR5's links as a polyline of (link, point in the link frame, m): the upper-arm tube runs
#: along its frame's z to (0, 0, 0.425), 0.12 m beside the elbow joint's origin
ARM_POLYLINE = (("shoulder_link", (0.0, 0.0, 0.0)), ("upper_arm_link", (0.0, 0.0, 0.0)),
                ("upper_arm_link", (0.0, 0.0, 0.425)), ("forearm_link", (0.0, 0.0, 0.0)),
                ("wrist_1_link", (0.0, 0.0, 0.0)), ("wrist_2_link", (0.0, 0.0, 0.0)),
                ("wrist_3_link", (0.0, 0.0, 0.0)), ("tool0", (0.0, 0.0, 0.0)))


def arm_polyline(kin: Ur5Kinematics, q_rad: FloatArray) -> FloatArray:
    """The vertices (N, 3) of :data:`ARM_POLYLINE` in ``base`` for joints ``q_rad`` (6,), m."""
    poses = [kin.link2base(q_rad, name) for name, _ in ARM_POLYLINE]
    return np.array([pose[:3, :3] @ point + pose[:3, 3] for pose, (_, point) in zip(poses, ARM_POLYLINE)])


def _densify(vertices: FloatArray, step_m: float = 0.03) -> FloatArray:
    """Points (M, 3) every ``step_m`` or closer along a polyline (N, 3)."""
    out = [vertices[:1]]
    for a, b in itertools.pairwise(vertices):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step_m)))
        out.append(a + np.outer(np.arange(1, n + 1) / n, b - a))
    return np.concatenate(out)


@dataclass(frozen=True)
class ViewSettings:
    """How calibration views are drawn and moved to (metres, degrees, radians)."""

    distance_m: tuple[float, float] = (0.22, 0.32)
    tilt_deg: tuple[float, float] = (15.0, 40.0)
    roll_deg: float = 60.0
    clearance_m: float = 0.05
    max_joint_step_rad: float = float(np.pi)
    path_samples: int = 24
    joint_speed_radps: float = 1.0
    joint_accel_radps2: float = 2.0
    settle_s: float = 0.3
    stratified: bool = True
    link_radius_m: float = 0.09
    image_margin_px: float = 10.0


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


def look_at(eye: FloatArray, target: FloatArray, roll_rad: float) -> FloatArray:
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
                 settings: ViewSettings = ViewSettings(), block: int = 20) -> list[FloatArray]:
    """``count`` camera2base poses (4, 4) viewing the board centre, seeded.

    ``board_size_m``: extent of the inner-corner grid (x, y), metres. Distance, tilt, azimuth
    and roll are Latin-hypercube samples in blocks of ``block`` poses (each quarter of the
    azimuth circle and of the roll range is used in every block), so no seed draws a set whose
    rotations cluster about one axis."""
    rng = np.random.default_rng(seed)
    centre = board2base[:3, :3] @ np.array([board_size_m[0] / 2, board_size_m[1] / 2, 0.0]) + board2base[:3, 3]
    outward = -board2base[:3, 2]  # the board's z points into it
    helper = np.array([0.0, 0.0, 1.0]) if abs(outward[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(outward, helper)
    u /= np.linalg.norm(u)
    v = np.cross(outward, u)
    poses: list[FloatArray] = []
    while len(poses) < count:
        n = min(block, count - len(poses)) if settings.stratified else 1
        if settings.stratified:
            strata = (np.array([rng.permutation(n) for _ in range(4)]) + rng.uniform(size=(4, n))) / n
        else:
            strata = rng.uniform(size=(4, 1))
        for d, t, a, r in strata.T:
            distance = settings.distance_m[0] + d * (settings.distance_m[1] - settings.distance_m[0])
            tilt = np.radians(settings.tilt_deg[0] + t * (settings.tilt_deg[1] - settings.tilt_deg[0]))
            azimuth = 2 * np.pi * a
            roll = np.radians(settings.roll_deg * (2 * r - 1))
            direction = np.cos(tilt) * outward + np.sin(tilt) * (np.cos(azimuth) * u + np.sin(azimuth) * v)
            poses.append(look_at(centre + distance * direction, centre, roll))
    return poses


def body_points(kin: Ur5Kinematics, q_rad: FloatArray, camera2flange: FloatArray) -> FloatArray:
    """Points (N, 3) in ``base`` (m) along the arm from the elbow on, the camera and the plug."""
    arm = _densify(arm_polyline(kin, q_rad)[3:], 0.05)
    flange = kin.flange2base(q_rad)
    tcp = flange @ kin.tcp2flange
    plug = np.linspace(flange[:3, 3], tcp[:3, 3], 5)
    return np.concatenate([arm, plug, (flange @ camera2flange)[None, :3, 3]])


def _unit(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v)


def _angle_to_cone(d: FloatArray, edges: FloatArray) -> float:
    """Angle (rad) from unit direction ``d`` (3,) to the convex cone spanned by the unit
    directions ``edges`` (N, 3), listed around it; 0 inside."""
    normals = np.cross(edges, np.roll(edges, -1, axis=0))
    inward = np.sign(np.dot(normals[0], edges[2]))  # orientation of the listing
    if np.all(inward * (normals @ d) >= 0):
        return 0.0
    best = np.pi
    for a, b, n in zip(edges, np.roll(edges, -1, axis=0), normals):
        n = _unit(n)
        p = d - np.dot(d, n) * n  # projection on the plane of the arc a-b
        if np.linalg.norm(p) > 1e-12:
            p = _unit(p)
            if np.dot(np.cross(a, p), n) >= 0 and np.dot(np.cross(p, b), n) >= 0:  # within the arc
                best = min(best, float(np.arcsin(min(1.0, abs(np.dot(d, n))))))
                continue
        best = min(best, float(np.arccos(np.clip(np.dot(d, a), -1, 1))), float(np.arccos(np.clip(np.dot(d, b), -1, 1))))
    return best


def board_hidden(kin: Ur5Kinematics, q_rad: FloatArray, camera2flange: FloatArray, board_outline_base: FloatArray,
                 link_radius_m: float) -> bool:
    """True when an arm link, taken as spheres of ``link_radius_m`` every 3 cm along
    :data:`ARM_POLYLINE`, would come between the camera and the board (``board_outline_base``:
    (4, 3) corners of the printed board in ``base``, m)."""
    base2camera = invert(kin.flange2base(q_rad) @ camera2flange)

    def to_camera(points: FloatArray) -> FloatArray:
        return points @ base2camera[:3, :3].T + base2camera[:3, 3]

    outline = to_camera(board_outline_base)
    if np.any(outline[:, 2] <= 0):
        return True
    edges = outline / np.linalg.norm(outline, axis=1, keepdims=True)
    board_distance = float(np.linalg.norm(outline, axis=1).min())
    for centre in to_camera(_densify(arm_polyline(kin, q_rad)[:-1], 0.03)):  # the wrist end: the camera's own mount
        distance = float(np.linalg.norm(centre))
        if distance <= link_radius_m:
            return True
        if distance - link_radius_m >= board_distance:
            continue
        if _angle_to_cone(centre / distance, edges) < np.arcsin(link_radius_m / distance):
            return True
    return False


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


def board_in_image(kin: Ur5Kinematics, q_rad: FloatArray, cell: _Cell, margin_px: float) -> bool:
    """True when the printed board projects ``margin_px`` inside the image (nominal mount)."""
    base2camera = invert(kin.flange2base(q_rad) @ cell.camera2flange)
    points = cell.board_outline_base @ base2camera[:3, :3].T + base2camera[:3, 3]
    if np.any(points[:, 2] <= 0):
        return False
    k = cell.camera_matrix_px
    uv = points[:, :2] / points[:, 2:] * k[[0, 1], [0, 1]] + k[:2, 2]
    width, height = cell.image_size_px
    return bool(np.all(uv >= margin_px) and np.all(uv <= np.array([width - 1, height - 1]) - margin_px))


@dataclass(frozen=True)
class _Cell:
    """What the planner knows of the cell (nominal, from the configuration)."""

    kin: Ur5Kinematics
    camera2flange: FloatArray
    face2base: FloatArray
    board_outline_base: FloatArray
    camera_matrix_px: FloatArray
    image_size_px: tuple[int, int]


def plan_view(cell: _Cell, q_now: FloatArray, tcp2base: FloatArray, seeds: list[FloatArray],
              settings: ViewSettings, max_step_rad: float | None = None) -> tuple[FloatArray | None, str]:
    """Joints (6,) for ``tcp2base`` reachable from ``q_now`` by a safe straight joint path
    (no joint turning more than ``max_step_rad``, None: any) with the board in clear view, or
    ``(None, reason)``."""
    kin = cell.kin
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
    if max_step_rad is not None and step > max_step_rad:
        return None, f"a joint would turn {step:.2f} rad > {max_step_rad:.2f} rad"
    if not path_is_clear(kin, q_now, q, cell.camera2flange, cell.face2base, settings.clearance_m,
                         settings.path_samples):
        return None, f"the path comes within {settings.clearance_m * 1000:.0f} mm of the car"
    if not board_in_image(kin, q, cell, settings.image_margin_px):
        return None, f"the board would not be {settings.image_margin_px:g} px inside the image"
    if board_hidden(kin, q, cell.camera2flange, cell.board_outline_base, settings.link_radius_m):
        return None, "the arm would hide the board"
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
    limits = SafetyLimits(max_joint_speed_radps=1.5, max_tcp_speed_mps=1.0)  # free-space moves, away from the car
    cam = cfg.camera.camera2flange
    camera2flange_nominal = pose_from_pos_rpy(cam.xyz_m, np.radians(cam.rpy_deg))
    port = cfg.port
    face2base = port2base_from(port.position_m, port.yaw_deg, port.tilt_deg, port.roll_deg)  # nominal: planning only
    images: list[np.ndarray] = []
    names: list[str] = []
    flanges: list[np.ndarray] = []
    skipped: list[str] = []
    with ChargingCell(cfg, seed=seed, limits=limits) as cell:
        robot, kin = cell.robot, cell.kinematics
        to_tcp = invert(camera2flange_nominal) @ robot.tcp2flange  # camera2base @ to_tcp = tcp2base
        intrinsics = cell.intrinsics
        outline = board_outline(board2base, board.inner_corners, board.square_m)
        planner = _Cell(kin, camera2flange_nominal, face2base, outline,
                        np.asarray(intrinsics.camera_matrix, float), (intrinsics.width_px, intrinsics.height_px))
        # first a transit to the hub view (square-on, 0.3 m): the only long move
        q_hub, reason = plan_view(planner, robot.state().q_rad.copy(), hub_pose(board2base, size) @ to_tcp,
                                  [robot.state().q_rad.copy()], settings)
        if q_hub is None:
            raise HardwareError(f"the hub calibration view (0.3 m in front of the board) cannot be reached: {reason}")
        _move(cell, q_hub, settings, "the transit to the hub calibration view")
        q_last = q_hub
        for index, camera2base in enumerate(camera_poses(board2base, size, max_tries, seed, settings)):
            if len(images) == count:
                break
            q_now = robot.state().q_rad.copy()
            q, reason = plan_view(planner, q_now, camera2base @ to_tcp, [q_now, q_last, q_hub], settings,
                                  settings.max_joint_step_rad)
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
    if len(images) < count:
        raise HardwareError(f"only {len(images)} of {count} calibration views could be reached safely in "
                            f"{max_tries} candidates (last skipped: {skipped[-1] if skipped else 'none'})")
    return SimViews(images, names, flanges, np.asarray(intrinsics.camera_matrix, float),
                    np.asarray(intrinsics.dist_coeffs, float), (intrinsics.width_px, intrinsics.height_px),
                    camera2flange_true, (cols, rows), board.square_m * 1000, skipped)


def board_outline(board2base: FloatArray, inner_corners: tuple[int, int], square_m: float) -> FloatArray:
    """Corners (4, 3) in ``base`` of the printed board (one square beyond the inner corners), m."""
    cols, rows = inner_corners
    local = np.array([[-1, -1], [cols, -1], [cols, rows], [-1, rows]], float) * square_m
    return local @ board2base[:3, :2].T + board2base[:3, 3]


def hub_pose(board2base: FloatArray, board_size_m: tuple[float, float], distance_m: float = 0.3) -> FloatArray:
    """camera2base (4, 4) on the board's normal through its centre, ``distance_m`` out, unrolled."""
    centre = board2base[:3, :3] @ np.array([board_size_m[0] / 2, board_size_m[1] / 2, 0.0]) + board2base[:3, 3]
    return look_at(centre - distance_m * board2base[:3, 2], centre, 0.0)


def _move(cell: ChargingCell, q: FloatArray, settings: ViewSettings, what: str) -> None:
    cell.robot.move_joints(q, settings.joint_speed_radps, settings.joint_accel_radps2)
    status = cell.run_until_settled(timeout_s=30.0)
    if status is not MotionStatus.DONE:
        raise HardwareError(f"{what} ended {status.value} ({cell.robot.engine.stop_reason})")


def _recover(cell: ChargingCell, q_back: FloatArray, settings: ViewSettings) -> None:
    """After a protective stop: reset it and return to the last good joints ``q_back``."""
    robot = cell.robot
    robot.reset_protective_stop()
    robot.move_joints(q_back, 0.3 * settings.joint_speed_radps, settings.joint_accel_radps2)
    status = cell.run_until_settled(timeout_s=30.0)
    if status is not MotionStatus.DONE:
        raise HardwareError(f"could not return to the last calibration view after a stop: {status.value} "
                            f"({robot.engine.stop_reason})")
