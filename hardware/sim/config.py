"""Settings of the simulated charging cell (pydantic v2), as found in a mission file's
``robot.settings`` section. Validate a dict with ``CellConfig.model_validate(d)``.

Frames: ``base`` (robot base, z up, metres); ``port`` (origin at the centre of the socket
opening on the housing face, z into the socket = insertion direction, x to the right and y
down as seen from the robot); ``flange`` (UR ``tool0``); ``camera`` (OpenCV optical frame).
Angles in degrees unless a name says ``_rad``. Every model refuses unknown keys.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from hardware.sim.field import FieldSettings
from hardware.sim.pih.config import PegInHoleSettings

Vec3 = tuple[float, float, float]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class PoseSettings(_Model):
    """A rigid transform: translation in metres, then fixed-axis roll/pitch/yaw in degrees
    (``R = Rz(yaw) Ry(pitch) Rx(roll)``, the URDF convention)."""

    xyz_m: Vec3 = Field((0.0, 0.0, 0.0), description="translation, metres")
    rpy_deg: Vec3 = Field((0.0, 0.0, 0.0), description="roll, pitch, yaw, degrees")


class RobotSettings(_Model):
    """The UR5 and its joint controllers."""

    home_q_rad: tuple[float, float, float, float, float, float] = Field(
        (3.404, -2.1074, 2.2328, -3.267, -1.8332, 0.0),
        description="joint angles at start, rad (TCP near (0.42, 0.15, 0.50) m, facing +x)",
    )
    position_gain: float = Field(0.3, gt=0.0, le=1.0, description="PyBullet joint motor kp")
    velocity_gain: float = Field(1.0, gt=0.0, le=2.0, description="PyBullet joint motor kd")


class PhysicsSettings(_Model):
    """Physics engine settings."""

    rate_hz: float = Field(
        1000.0, ge=240.0, le=10000.0,
        description="physics steps per second; 1 kHz keeps a 0.4 mm clearance fit clean",
    )
    solver_iterations: int = Field(50, ge=10, le=500, description="constraint solver iterations")
    gravity_mps2: float = Field(9.81, ge=0.0, le=20.0, description="gravity along -z, m/s^2")


class PortSettings(_Model):
    """Pose of the charging port (the socket opening centre) in ``base``."""

    position_m: Vec3 = Field((0.72, 0.15, 0.45), description="socket opening centre in base, m")
    yaw_deg: float = Field(0.0, ge=-45, le=45, description="turn of the port axis about base z")
    tilt_deg: float = Field(
        0.0, ge=-30, le=30,
        description="tilt of the port face about the port x axis; > 0 turns the port axis "
        "(and the cover face) to point upward toward the robot",
    )
    roll_deg: float = Field(0.0, ge=-30, le=30, description="turn about the port axis")


class SocketSettings(_Model):
    """The socket hole in the housing and the plug that mates with it."""

    plug_shape: Literal["round", "square"] = Field("round", description="plug cross-section")
    plug_diameter_m: float = Field(
        0.020, ge=0.008, le=0.06, description="plug diameter (square: side length), m"
    )
    radial_clearance_m: float = Field(
        0.0004, ge=0.0001, le=0.002, description="hole radius minus plug radius per side, m"
    )
    depth_m: float = Field(0.025, ge=0.020, le=0.08, description="depth face -> seat, m")
    chamfer_m: float = Field(
        0.0015, ge=0.0, le=0.005, description="45-degree entry chamfer, radial width = depth, m"
    )
    sides: int = Field(8, ge=8, le=32, description="polygon sides approximating a round hole")
    face_radius_m: float = Field(0.065, ge=0.04, le=0.2, description="housing face radius, m")
    friction: float = Field(0.3, ge=0.0, le=2.0, description="lateral friction of the housing")


class CoverSettings(_Model):
    """The swivel cover: a plate turning in front of the housing face about a pin parallel to
    the port axis. Held closed by a detent, over-centre past ``toggle_deg`` (bistable)."""

    pivot_xy_m: tuple[float, float] = Field(
        (0.0, 0.045), description="pin position in the port x-y plane, m (y > 0 is below)"
    )
    width_m: float = Field(0.05, ge=0.03, le=0.12, description="plate width (port x), m")
    length_up_m: float = Field(0.075, ge=0.05, le=0.15, description="plate from pin upward, m")
    length_down_m: float = Field(0.010, ge=0.0, le=0.05, description="plate below the pin, m")
    thickness_m: float = Field(0.003, ge=0.001, le=0.01, description="plate thickness, m")
    gap_m: float = Field(0.0015, ge=0.0005, le=0.01, description="gap plate -> housing face, m")
    detent_torque_nm: float = Field(
        0.05, ge=0.0, le=1.0, description="largest torque the detent resists with, N m"
    )
    damping_nms: float = Field(0.001, ge=0.0, le=0.1, description="hinge viscous damping")
    toggle_deg: float = Field(30.0, ge=10.0, le=80.0, description="over-centre angle, deg")
    open_deg: float = Field(105.0, ge=85.0, le=150.0, description="open stop angle, deg")
    friction: float = Field(0.8, ge=0.0, le=2.0, description="lateral friction of the plate")
    mass_kg: float = Field(0.02, gt=0.0, le=0.5, description="plate mass, kg")


class TagSettings(_Model):
    """The printed tag on the cover. Tag frame: corner A at the origin, x along AB (to the
    right), y along AD (down), z into the cover (OpenCV ``solvePnP`` object frame)."""

    kind: Literal["texture", "aruco"] = Field("texture", description="printed pattern")
    size_m: tuple[float, float] = Field((0.034, 0.024), description="(AB, AD) lengths, m")
    center_xy_m: tuple[float, float] = Field(
        (0.0, 0.0), description="tag centre in the port x-y plane with the cover closed, m"
    )
    texture_seed: int = Field(2021, ge=0, description="seed of the textured pattern")
    texture_px_per_m: float = Field(10000.0, ge=2000, le=40000, description="texture pixels/m")
    aruco_id: int = Field(7, ge=0, le=49, description="marker id in DICT_4X4_50")


class CameraSettings(_Model):
    """The eye-in-hand camera (pinhole, no distortion; OpenCV conventions)."""

    width_px: int = Field(640, ge=64, le=2048, description="image width, px")
    height_px: int = Field(480, ge=48, le=2048, description="image height, px")
    fx_px: float = Field(600.0, gt=50.0, description="focal length x, px")
    fy_px: float = Field(600.0, gt=50.0, description="focal length y, px")
    cx_px: float | None = Field(None, description="principal point x, px (None: image centre)")
    cy_px: float | None = Field(None, description="principal point y, px (None: image centre)")
    camera2flange: PoseSettings = Field(
        PoseSettings(xyz_m=(0.045, 0.0915, 0.17), rpy_deg=(-15.0, 6.5, 178.0)),
        description="camera optical frame in the flange frame (cf. the paper's calibration)",
    )
    near_m: float = Field(0.02, gt=0.0, description="near clip plane, m")
    far_m: float = Field(3.0, gt=0.1, description="far clip plane, m")
    noise_std_dn: float = Field(2.0, ge=0.0, le=50.0, description="Gaussian pixel noise, DN")
    light_direction: Vec3 = Field((-0.6, 0.3, 1.0), description="light direction in base")
    light_ambient: float = Field(0.6, ge=0.0, le=1.0, description="ambient light coefficient")
    light_diffuse: float = Field(0.5, ge=0.0, le=1.0, description="diffuse light coefficient")
    light_specular: float = Field(0.05, ge=0.0, le=1.0, description="specular coefficient")

    @model_validator(mode="after")
    def _clip(self) -> CameraSettings:
        if self.far_m <= self.near_m:
            raise ValueError(f"far_m must exceed near_m, got near {self.near_m}, far {self.far_m}")
        return self


class FtSettings(_Model):
    """The wrist force/torque sensor (defaults of the order of an OnRobot HEX-70-XE-200N)."""

    bias_force_n: Vec3 = Field((0.8, -0.5, 1.2), description="constant force offset, N")
    bias_torque_nm: Vec3 = Field((0.02, -0.01, 0.005), description="constant torque offset")
    noise_force_std_n: float = Field(0.15, ge=0.0, le=10.0, description="force noise std, N")
    noise_torque_std_nm: float = Field(0.005, ge=0.0, le=1.0, description="torque noise, N m")
    filter_cutoff_hz: float = Field(
        200.0, ge=5.0, le=2000.0, description="first-order low-pass on the raw reading, Hz"
    )
    sensor_mass_kg: float = Field(0.15, gt=0.0, le=2.0, description="tool-side sensor mass")


class MountSettings(_Model):
    """Compliant plug mount: 3 prismatic + 2 tilt joints driven by explicit spring-dampers."""

    lateral_stiffness_npm: float = Field(15000.0, ge=500.0, le=1e6, description="x and y, N/m")
    axial_stiffness_npm: float = Field(20000.0, ge=1000.0, le=1e6, description="z, N/m")
    tilt_stiffness_nmprad: float = Field(300.0, ge=5.0, le=1e5, description="about x, y")
    damping_ratio: float = Field(0.7, ge=0.05, le=2.0, description="of each spring")
    lateral_travel_m: float = Field(0.004, ge=0.0005, le=0.02, description="+- stop, m")
    axial_travel_m: float = Field(0.010, ge=0.0005, le=0.03, description="+- stop, m")
    tilt_travel_deg: float = Field(5.0, ge=0.5, le=20.0, description="+- stop, deg")


class PlugSettings(_Model):
    """The plug body behind the mount (its tip is the TCP)."""

    length_m: float = Field(0.18, ge=0.05, le=0.3, description="mount pivot -> tip, m")
    mass_kg: float = Field(0.35, gt=0.0, le=3.0, description="plug mass, kg")
    friction: float = Field(0.8, ge=0.0, le=2.0, description="lateral friction of the plug")


class ChessboardSettings(_Model):
    """A chessboard target fixed in the cell for hand-eye calibration. Board frame: origin at
    the first inner corner, x along the rows of inner corners, y along the columns, z into
    the board (OpenCV ``findChessboardCorners`` object points ``(i*s, j*s, 0)``)."""

    enabled: bool = Field(False, description="place the board in the cell")
    inner_corners: tuple[int, int] = Field((8, 6), description="(cols, rows) of inner corners")
    square_m: float = Field(0.015, ge=0.005, le=0.1, description="square side, m")
    board2base: PoseSettings = Field(
        PoseSettings(xyz_m=(0.68, 0.2, 0.28), rpy_deg=(-90.0, 0.0, -90.0)),
        description="pose of the board frame in base (default: upright, facing the robot)",
    )


class RandomizationSettings(_Model):
    """Scene randomization drawn from the run seed (uniform in +-range; off by default)."""

    enabled: bool = Field(False, description="apply the ranges below")
    port_position_m: float = Field(0.010, ge=0.0, le=0.1, description="+- per axis, m")
    port_orientation_deg: float = Field(3.0, ge=0.0, le=20.0, description="+- yaw and roll")
    cover_tilt_deg: float = Field(5.0, ge=0.0, le=20.0, description="+- tilt of the port face")
    detent_rel: float = Field(0.3, ge=0.0, le=0.9, description="+- relative detent torque")
    cover_friction_rel: float = Field(0.2, ge=0.0, le=0.9, description="+- relative friction")
    ft_bias_force_n: float = Field(2.0, ge=0.0, le=20.0, description="+- force bias per axis")
    ft_bias_torque_nm: float = Field(0.05, ge=0.0, le=2.0, description="+- torque bias")
    ft_noise_rel: float = Field(0.3, ge=0.0, le=0.9, description="+- relative noise std")
    camera_noise_rel: float = Field(0.5, ge=0.0, le=0.9, description="+- relative image noise")
    light_rel: float = Field(0.3, ge=0.0, le=0.9, description="+- relative light levels")
    camera_mount_position_m: float = Field(0.0, ge=0.0, le=0.02, description="+- mount, m")
    camera_mount_orientation_deg: float = Field(0.0, ge=0.0, le=5.0, description="+- deg")


class CellConfig(_Model):
    """The whole simulated charging cell."""

    robot: RobotSettings = Field(RobotSettings(), description="UR5 home pose, joint gains")
    physics: PhysicsSettings = Field(PhysicsSettings(), description="physics rate, solver")
    port: PortSettings = Field(PortSettings(), description="charging port pose in base")
    socket: SocketSettings = Field(SocketSettings(), description="socket hole and plug fit")
    cover: CoverSettings = Field(CoverSettings(), description="swivel cover and detent")
    tag: TagSettings = Field(TagSettings(), description="printed tag on the cover")
    camera: CameraSettings = Field(CameraSettings(), description="wrist camera")
    ft: FtSettings = Field(FtSettings(), description="wrist force/torque sensor")
    mount: MountSettings = Field(MountSettings(), description="compliant plug mount")
    plug: PlugSettings = Field(PlugSettings(), description="plug body")
    chessboard: ChessboardSettings = Field(ChessboardSettings(), description="calibration board")
    randomization: RandomizationSettings = Field(
        RandomizationSettings(), description="seeded scene randomization"
    )
    field: FieldSettings = Field(FieldSettings(), description="field conditions: lens distortion, blur, exposure, "
                                 "F/T drift, hand-eye error, wide port placement (off by default; preset: field)")
    layout: Literal["charging_port", "peg_in_hole"] = Field(
        "charging_port", description="which cell to build: the EV charging port, or the peg-in-hole "
        "table (its own section peg_in_hole; physics and ft apply to both; docs/peg_in_hole.md)"
    )
    peg_in_hole: PegInHoleSettings = Field(
        PegInHoleSettings.model_validate({}), description="the peg-in-hole table (layout: peg_in_hole)"
    )

    @model_validator(mode="after")
    def _cover_covers_socket(self) -> CellConfig:
        hole_r = self.socket.plug_diameter_m / 2 + self.socket.radial_clearance_m
        reach = self.socket.chamfer_m + hole_r
        px, py = self.cover.pivot_xy_m
        top = py - self.cover.length_up_m
        if not (abs(px) + reach <= self.cover.width_m / 2 and top <= -reach and py > reach):
            raise ValueError(
                "expected the closed cover to hide the socket opening (radius "
                f"{reach * 1000:.1f} mm incl. chamfer) with its pin below it; got pin "
                f"({px * 1000:.1f}, {py * 1000:.1f}) mm, width {self.cover.width_m * 1000:.1f} mm,"
                f" reaching up to y={top * 1000:.1f} mm"
            )
        return self
