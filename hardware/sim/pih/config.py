"""Settings of the peg-in-hole layout (``robot.settings.sim.peg_in_hole`` of a mission with
``layout: peg_in_hole``), pydantic v2. Every model refuses unknown keys, NaN and infinity.

Frames: ``base`` (robot base, z up, metres; the table top is the plane z = ``table.top_z_m``);
``faceplate`` (origin at the centre of the plate's top face, x along its long side, y along
its short side, z up out of the top face); ``hole`` (origin at the centre of a hole's opening
in the top face, z into the hole, x along the faceplate's x, y = z cross x); ``tcp`` (the
peg tip, z out of the tip along the peg axis); ``depth_camera`` (OpenCV optical frame).
Lengths in metres, angles in degrees unless a name says ``_rad``.

This module imports nothing of chargehand's, so :mod:`hardware.sim.config` can embed it.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class HoleSettings(_Model):
    """One hole of the faceplate: a through hole with a 45-degree entry chamfer."""

    shape: Literal["round", "square"] = Field(description="cross-section")
    size_m: float = Field(gt=0.01, le=0.08, description="diameter (round) or side (square), m")
    chamfer_m: float = Field(ge=0.0, le=0.01, description="45-degree chamfer: width = depth, m")
    center_xy_m: Vec2 = Field(description="centre of the opening in the faceplate frame, m")


class FaceplateSettings(_Model):
    """The Cranfield benchmark faceplate (after Collins et al. 1985, as used by the paper): a
    plate with a round hole for the tight shaft and square holes for the square pegs. PyBullet
    collides convex shapes only: every hole is built from boxes (``sides`` flats for the round
    one)."""

    size_m: Vec2 = Field((0.24, 0.16), description="plate length (x) and width (y), m")
    thickness_m: float = Field(0.02, ge=0.01, le=0.06, description="plate thickness = hole depth, m")
    holes: dict[str, HoleSettings] = Field(
        {"round": HoleSettings(shape="round", size_m=0.043, chamfer_m=0.005, center_xy_m=(-0.05, 0.0)),
         "square_1": HoleSettings(shape="square", size_m=0.032, chamfer_m=0.003, center_xy_m=(0.06, 0.04)),
         "square_2": HoleSettings(shape="square", size_m=0.032, chamfer_m=0.003, center_xy_m=(0.06, -0.04))},
        description="holes by name (the paper: round 43 mm, 5 mm chamfer; square 32 mm, 3 mm chamfer)")
    round_sides: int = Field(8, ge=8, le=32, description="flats of the polygon approximating a round hole")
    position_m: Vec2 = Field((0.50, 0.12), description="nominal centre of the plate on the table, base x, y, m")
    yaw_deg: float = Field(0.0, ge=-180, le=180, description="nominal turn of the plate about base z, deg")
    friction: float = Field(0.5, ge=0.0, le=2.0, description="lateral friction of the plate")

    @model_validator(mode="after")
    def _holes_fit(self) -> FaceplateSettings:
        if not self.holes:
            raise ValueError("holes: expected at least one hole")
        half = (self.size_m[0] / 2, self.size_m[1] / 2)
        cells = {n: (h, hole_reach_m(h, self.round_sides)) for n, h in self.holes.items()}
        for name, (hole, reach) in cells.items():
            cx, cy = hole.center_xy_m
            if abs(cx) + reach > half[0] - 0.002 or abs(cy) + reach > half[1] - 0.002:
                raise ValueError(f"holes.{name}: its walls (reach {reach * 1000:.1f} mm from the centre) "
                                 f"must stay inside the {self.size_m[0] * 1000:.0f} x "
                                 f"{self.size_m[1] * 1000:.0f} mm plate")
        names = sorted(cells)
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                (ha, ra), (hb, rb) = cells[a], cells[b]
                dx = abs(ha.center_xy_m[0] - hb.center_xy_m[0])
                dy = abs(ha.center_xy_m[1] - hb.center_xy_m[1])
                if max(dx, dy) < ra + rb:
                    raise ValueError(f"holes.{a} and holes.{b}: their walls overlap; move them apart")
        return self


def cell_half_size_m(hole: HoleSettings) -> float:
    """Half-size of the square cell around a hole that its wall boxes fill (the rest of the
    plate is plain boxes), m: the opening with its chamfer plus a 4 mm rim."""
    return hole.size_m / 2 + hole.chamfer_m + 0.004


def wall_radius_m(hole: HoleSettings) -> float:
    """How far (along their side normals) a hole's wall boxes reach from its centre, m: far
    enough to cover the corners of its square cell."""
    s = cell_half_size_m(hole)
    return s if hole.shape == "square" else s * math.sqrt(2.0)


def hole_reach_m(hole: HoleSettings, round_sides: int) -> float:
    """A bound on how far the wall boxes of a hole reach from its centre along x or y, m."""
    sides = 4 if hole.shape == "square" else round_sides
    return wall_radius_m(hole) * 1.02 / math.cos(math.pi / sides)


class PegSettings(_Model):
    """The pegs (the paper: tight shaft 42.4 mm, square 30 mm, both 120 mm long)."""

    shape: Literal["round", "square"] = Field("round", description="which peg the gripper holds")
    round_diameter_m: float = Field(0.0424, gt=0.01, le=0.08, description="round peg diameter, m")
    square_side_m: float = Field(0.030, gt=0.01, le=0.08, description="square peg side, m")
    length_m: float = Field(0.12, ge=0.05, le=0.25, description="peg length, m")
    round_mass_kg: float = Field(0.30, gt=0.0, le=3.0, description="round peg mass, kg")
    square_mass_kg: float = Field(0.20, gt=0.0, le=3.0, description="square peg mass, kg")
    friction: float = Field(0.6, ge=0.0, le=2.0, description="lateral friction of the peg")

    @property
    def width_m(self) -> float:
        """Diameter or side of the held peg, m."""
        return self.round_diameter_m if self.shape == "round" else self.square_side_m

    @property
    def mass_kg(self) -> float:
        """Mass of the held peg, kg."""
        return self.round_mass_kg if self.shape == "round" else self.square_mass_kg


class GripperSettings(_Model):
    """The grasp's compliance: 3 prismatic + 2 tilt spring-dampers at the peg's centre of mass
    (the same model as the EV plug mount, with a gripper's stiffness)."""

    lateral_stiffness_npm: float = Field(10000.0, ge=500.0, le=1e6, description="x and y, N/m")
    axial_stiffness_npm: float = Field(20000.0, ge=1000.0, le=1e6, description="z, N/m")
    tilt_stiffness_nmprad: float = Field(100.0, ge=5.0, le=1e5, description="about x and y, N m/rad")
    damping_ratio: float = Field(0.7, ge=0.05, le=2.0, description="of each spring")
    lateral_travel_m: float = Field(0.004, ge=0.0005, le=0.02, description="+- stop, m")
    axial_travel_m: float = Field(0.008, ge=0.0005, le=0.03, description="+- stop, m")
    tilt_travel_deg: float = Field(5.0, ge=0.5, le=20.0, description="+- stop, deg")
    body_length_m: float = Field(0.03, ge=0.0, le=0.15, description="gripper body between the F/T and the peg, m")


class DepthCameraSettings(_Model):
    """A fixed depth camera over the table (structured-light class, e.g. a Kinect v1 / RealSense
    D4xx at ~1 m). Depth noise std ``noise_const_m + noise_quad_m_per_m2 * (z - 0.4)^2`` (Nguyen
    et al. 2012 for the Kinect); dropouts at random pixels and next to depth edges."""

    position_m: Vec3 = Field((0.95, 0.12, 0.75), description="optical centre in base, m")
    look_at_m: Vec3 = Field((0.48, 0.10, 0.0), description="point on the optical axis, base, m")
    width_px: int = Field(640, ge=64, le=1920, description="image width, px")
    height_px: int = Field(480, ge=48, le=1080, description="image height, px")
    fx_px: float = Field(570.0, gt=50.0, le=5000.0, description="focal length (fx = fy), px")
    near_m: float = Field(0.25, gt=0.01, le=2.0, description="closest valid depth, m")
    far_m: float = Field(2.5, gt=0.2, le=10.0, description="farthest valid depth, m")
    noise_const_m: float = Field(0.0012, ge=0.0, le=0.05, description="depth noise std at 0.4 m, m")
    noise_quad_m_per_m2: float = Field(0.0019, ge=0.0, le=0.05, description="growth of the std with (z - 0.4 m)^2")
    dropout_fraction: float = Field(0.01, ge=0.0, le=0.5, description="pixels lost at random")
    edge_jump_m: float = Field(0.01, ge=0.001, le=0.5, description="a neighbour this much farther makes an edge")
    edge_dropout_probability: float = Field(0.5, ge=0.0, le=1.0, description="edge pixels lost")

    @model_validator(mode="after")
    def _clip(self) -> DepthCameraSettings:
        if self.far_m <= self.near_m:
            raise ValueError(f"far_m must exceed near_m, got near {self.near_m}, far {self.far_m}")
        d = [a - b for a, b in zip(self.look_at_m, self.position_m, strict=True)]
        if math.hypot(*d) < 0.05:
            raise ValueError("look_at_m must be at least 0.05 m from position_m")
        return self


class PihRandomizationSettings(_Model):
    """Seeded draws of the peg-in-hole scene (uniform in +-range; off by default)."""

    enabled: bool = Field(False, description="apply the ranges below")
    faceplate_position_m: float = Field(0.05, ge=0.0, le=0.15, description="+- plate x and y on the table, m")
    faceplate_yaw_deg: float = Field(20.0, ge=0.0, le=180.0, description="+- plate turn about base z, deg")
    grasp_position_m: float = Field(0.001, ge=0.0, le=0.005, description="+- peg offset in the gripper per axis, m")
    grasp_orientation_deg: float = Field(1.0, ge=0.0, le=5.0, description="+- peg tilt in the gripper per axis, deg")
    ft_bias_force_n: float = Field(2.0, ge=0.0, le=20.0, description="+- F/T force bias per axis, N")
    ft_bias_torque_nm: float = Field(0.05, ge=0.0, le=2.0, description="+- F/T torque bias per axis, N m")
    ft_noise_rel: float = Field(0.3, ge=0.0, le=0.9, description="+- relative F/T noise std")
    depth_noise_rel: float = Field(0.3, ge=0.0, le=0.9, description="+- relative depth noise std")
    camera_calibration_position_m: float = Field(
        0.0003, ge=0.0, le=0.01, description="+- error of the depth camera's calibrated position per axis, m")
    camera_calibration_orientation_deg: float = Field(
        0.03, ge=0.0, le=2.0, description="+- error of its calibrated orientation per axis, deg")
    depth_scale_rel: float = Field(0.0005, ge=0.0, le=0.02, description="+- relative depth scale error")


class PegInHoleSettings(_Model):
    """The peg-in-hole table: faceplate, peg, gripper, depth camera, home posture, randomization.
    The F/T sensor (``ft``) and the physics (``physics``) are the cell's own sections."""

    home_q_rad: tuple[float, float, float, float, float, float] = Field(
        (1.9823, -1.7854, 1.4533, -1.2387, -1.5708, -2.7301),
        description="joint angles at start, rad (peg pointing down at (0.25, -0.30, 0.35) m, "
                    "out of the depth camera's view of the faceplate)")
    table_top_z_m: float = Field(0.0, ge=-0.5, le=0.5, description="height of the table top in base, m")
    faceplate: FaceplateSettings = Field(FaceplateSettings.model_validate({}), description="the Cranfield faceplate")
    peg: PegSettings = Field(PegSettings.model_validate({}), description="the pegs; shape says which one is held")
    gripper: GripperSettings = Field(GripperSettings.model_validate({}), description="compliance of the grasp")
    depth_camera: DepthCameraSettings = Field(DepthCameraSettings.model_validate({}), description="fixed depth camera")
    randomization: PihRandomizationSettings = Field(PihRandomizationSettings.model_validate({}),
                                                    description="seeded scene randomization")
