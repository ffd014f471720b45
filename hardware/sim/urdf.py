"""Tiny URDF text builders (boxes, cylinders, meshes, links, joints) and an OBJ quad writer."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hardware.transforms import FloatArray, rpy_from_rotmat

Rgba = tuple[float, float, float, float]


def _fmt(values: Sequence[float] | FloatArray) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def origin_xml(pose: FloatArray | None) -> str:
    """``<origin>`` element of a pose (4, 4); identity when None."""
    if pose is None:
        return '<origin xyz="0 0 0" rpy="0 0 0"/>'
    return f'<origin xyz="{_fmt(pose[:3, 3])}" rpy="{_fmt(rpy_from_rotmat(pose[:3, :3]))}"/>'


@dataclass
class Shape:
    """One geometry of a link: ``kind`` is box (size = full extents), cylinder (radius,
    length along z) or mesh (filename, scale)."""

    kind: str
    pose: FloatArray
    size: tuple[float, ...] = ()
    filename: str = ""
    rgba: Rgba | None = (0.3, 0.3, 0.3, 1.0)
    collide: bool = True
    visual: bool = True

    def geometry_xml(self) -> str:
        if self.kind == "box":
            return f'<geometry><box size="{_fmt(self.size)}"/></geometry>'
        if self.kind == "cylinder":
            return (f'<geometry><cylinder radius="{self.size[0]:.9g}" '
                    f'length="{self.size[1]:.9g}"/></geometry>')
        return f'<geometry><mesh filename="{self.filename}" scale="1 1 1"/></geometry>'


@dataclass
class Link:
    """A URDF link: mass (kg), centre of mass pose, diagonal inertia (kg m^2), shapes."""

    name: str
    mass_kg: float = 0.0
    com: FloatArray | None = None
    inertia_diag: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shapes: list[Shape] = field(default_factory=list)

    def xml(self) -> str:
        ix, iy, iz = self.inertia_diag
        parts = [f'<link name="{self.name}">',
                 f'<inertial>{origin_xml(self.com)}<mass value="{self.mass_kg:.9g}"/>'
                 f'<inertia ixx="{ix:.9g}" ixy="0" ixz="0" iyy="{iy:.9g}" iyz="0" '
                 f'izz="{iz:.9g}"/></inertial>']
        for i, s in enumerate(self.shapes):
            if s.visual:
                mat = ""
                if s.rgba is not None:
                    mat = (f'<material name="{self.name}_m{i}"><color rgba="{_fmt(s.rgba)}"/>'
                           "</material>")
                parts.append(f"<visual>{origin_xml(s.pose)}{s.geometry_xml()}{mat}</visual>")
            if s.collide:
                parts.append(f"<collision>{origin_xml(s.pose)}{s.geometry_xml()}</collision>")
        parts.append("</link>")
        return "".join(parts)


@dataclass
class Joint:
    """A URDF joint; ``limits`` = (lower, upper) for revolute (rad) / prismatic (m)."""

    name: str
    kind: str
    parent: str
    child: str
    origin: FloatArray | None = None
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    limits: tuple[float, float] = (0.0, 0.0)
    effort: float = 1000.0
    velocity: float = 10.0

    def xml(self) -> str:
        body = (f'<joint name="{self.name}" type="{self.kind}"><parent link="{self.parent}"/>'
                f'<child link="{self.child}"/>{origin_xml(self.origin)}')
        if self.kind != "fixed":
            body += (f'<axis xyz="{_fmt(self.axis)}"/><limit lower="{self.limits[0]:.9g}" '
                     f'upper="{self.limits[1]:.9g}" effort="{self.effort:.9g}" '
                     f'velocity="{self.velocity:.9g}"/><dynamics damping="0" friction="0"/>')
        return body + "</joint>"


def box_inertia(mass_kg: float, size_m: Sequence[float]) -> tuple[float, float, float]:
    """Diagonal inertia (kg m^2) of a solid box with full extents ``size_m``."""
    x, y, z = size_m
    k = mass_kg / 12.0
    return (k * (y * y + z * z), k * (x * x + z * z), k * (x * x + y * y))


def cylinder_inertia(
    mass_kg: float, radius_m: float, length_m: float
) -> tuple[float, float, float]:
    """Diagonal inertia (kg m^2) of a solid cylinder along z about its centre."""
    ixy = mass_kg * (3 * radius_m**2 + length_m**2) / 12.0
    return (ixy, ixy, 0.5 * mass_kg * radius_m**2)


def robot_xml(name: str, links: Sequence[Link], joints: Sequence[Joint]) -> str:
    """A complete ``<robot>`` document."""
    return (f'<?xml version="1.0"?>\n<robot name="{name}">' + "".join(link.xml() for link in links)
            + "".join(j.xml() for j in joints) + "</robot>\n")


def quad_obj_text(width_m: float, height_m: float) -> str:
    """OBJ text of a textured rectangle in its x-y plane: corner A at the origin, x along
    AB (width), y along AD (height), facing -z (both windings, so it shows from either side).
    Texture row 0 (the image top) maps to the A-B edge."""
    w, h = width_m, height_m
    return (
        "# tag quad: A(0,0) B(w,0) C(w,h) D(0,h)\n"
        f"v 0 0 0\nv {w:.9g} 0 0\nv {w:.9g} {h:.9g} 0\nv 0 {h:.9g} 0\n"
        "vt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\n"
        "vn 0 0 -1\nvn 0 0 1\n"
        "f 1/1/1 3/3/1 2/2/1\nf 1/1/1 4/4/1 3/3/1\n"
        "f 1/1/2 2/2/2 3/3/2\nf 1/1/2 3/3/2 4/4/2\n"
    )


def np_pose(rotmat: FloatArray | None = None, pos: Sequence[float] = (0.0, 0.0, 0.0)) -> FloatArray:
    """Pose (4, 4) from an optional rotation matrix and a position, metres."""
    pose = np.eye(4)
    if rotmat is not None:
        pose[:3, :3] = rotmat
    pose[:3, 3] = pos
    return pose
