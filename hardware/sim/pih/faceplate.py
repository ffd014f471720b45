"""The Cranfield faceplate: collision boxes (PyBullet collides convex shapes only) and one
triangle mesh of its surface (the visual the depth camera sees, and the part model perception
samples its points from).

Faceplate frame: origin at the centre of the top face, x along the long side, y along the short
side, z up; the plate fills z in [-thickness, 0]. Each hole sits in a square cell (half-size
:func:`~hardware.sim.pih.config.cell_half_size_m`) filled by its own boxes, per polygon side
(normals at ``360 i / sides`` deg): a face box (z in [-chamfer, 0]), a chamfer box tilted
45 deg, and a wall box (z in [-thickness, -chamfer]). The rest of the plate is a few plain
boxes. The hole is the region all those boxes leave free; the table closes it at the bottom.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from hardware.sim.pih.config import FaceplateSettings, HoleSettings, cell_half_size_m, wall_radius_m
from hardware.transforms import FloatArray

#: hole frame in the faceplate frame at the hole's centre: x along the plate's x, z down (into
#: the hole), y = z cross x
HOLE_ROT = np.diag([1.0, -1.0, -1.0])
_CHAMFER_BACKING_M = 0.004


@dataclass(frozen=True)
class Box:
    """A box of the plate: full extents ``size_m`` (3,), placed by ``box2faceplate`` (4, 4)."""

    box2faceplate: FloatArray
    size_m: tuple[float, float, float]


def sides_of(hole: HoleSettings, round_sides: int) -> int:
    """Number of flats of a hole's polygon."""
    return 4 if hole.shape == "square" else round_sides


def hole2faceplate(fp: FaceplateSettings, name: str) -> FloatArray:
    """The frame of hole ``name`` in the faceplate frame, (4, 4): origin at the centre of its
    opening in the top face, z into the hole. KeyError if there is no such hole."""
    hole = fp.holes[name]
    out = np.eye(4)
    out[:3, :3] = HOLE_ROT
    out[:2, 3] = hole.center_xy_m
    return out


def _rot_z(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _pose(rot: FloatArray, pos: FloatArray) -> FloatArray:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = pos
    return out


def hole_boxes(hole: HoleSettings, round_sides: int, thickness_m: float) -> list[Box]:
    """The boxes around one hole, in the faceplate frame."""
    n = sides_of(hole, round_sides)
    r_in, c = hole.size_m / 2, hole.chamfer_m
    r_out = wall_radius_m(hole)
    tan_half = math.tan(math.pi / n)
    centre = np.array([*hole.center_xy_m, 0.0])
    up = np.array([0.0, 0.0, 1.0])
    boxes = []
    for i in range(n):
        rot = _rot_z(2 * math.pi * i / n)
        radial, tang = rot[:, 0], rot[:, 1]
        width = 2 * r_out * tan_half * 1.02
        if c > 0:
            size = (r_out - r_in - c, width, c)
            pos = centre + radial * (r_in + c + size[0] / 2) - up * c / 2
            boxes.append(Box(_pose(rot, pos), size))
            # chamfer: the face from (r_in + c, z = 0) down to (r_in, z = -c), material behind it
            t = _CHAMFER_BACKING_M
            n_mat = (radial - up) / math.sqrt(2)
            along = (-radial - up) / math.sqrt(2)
            rot_c = np.column_stack([along, tang, n_mat])
            if np.linalg.det(rot_c) < 0:
                rot_c[:, 1] = -tang
            mid = centre + radial * (r_in + c / 2) - up * c / 2
            size_c = (c * math.sqrt(2), 2 * (r_in + c + t) * tan_half * 1.02, t)
            boxes.append(Box(_pose(rot_c, mid + n_mat * t / 2), size_c))
        size_w = (r_out - r_in, width, thickness_m - c)
        pos_w = centre + radial * (r_in + size_w[0] / 2) - up * (c + size_w[2] / 2)
        boxes.append(Box(_pose(rot, pos_w), size_w))
    return boxes


def _plain_rectangles(fp: FaceplateSettings) -> list[tuple[float, float, float, float]]:
    """The plate minus the hole cells as axis-aligned rectangles (x0, x1, y0, y1), m: a grid on
    every cell edge, cells outside the hole cells merged along x."""
    lx, ly = fp.size_m[0] / 2, fp.size_m[1] / 2
    squares = []
    for hole in fp.holes.values():
        s = cell_half_size_m(hole)
        cx, cy = hole.center_xy_m
        squares.append((cx - s, cx + s, cy - s, cy + s))
    xs = sorted({-lx, lx, *(v for q in squares for v in q[:2])})
    ys = sorted({-ly, ly, *(v for q in squares for v in q[2:])})
    out = []
    for y0, y1 in itertools.pairwise(ys):
        run: list[float] | None = None
        for x0, x1 in itertools.pairwise(xs):
            mx, my = (x0 + x1) / 2, (y0 + y1) / 2
            inside = any(q[0] < mx < q[1] and q[2] < my < q[3] for q in squares)
            if inside:
                if run:
                    out.append((run[0], run[1], y0, y1))
                run = None
            elif run is None:
                run = [x0, x1]
            else:
                run[1] = x1
        if run:
            out.append((run[0], run[1], y0, y1))
    return out


def faceplate_boxes(fp: FaceplateSettings) -> list[Box]:
    """Every collision box of the plate, in the faceplate frame."""
    t = fp.thickness_m
    boxes = [Box(_pose(np.eye(3), np.array([(x0 + x1) / 2, (y0 + y1) / 2, -t / 2])), (x1 - x0, y1 - y0, t))
             for x0, x1, y0, y1 in _plain_rectangles(fp)]
    for hole in fp.holes.values():
        boxes += hole_boxes(hole, fp.round_sides, t)
    return boxes


# ---------------------------------------------------------------------------------- the mesh
def _ring_angles(n: int) -> FloatArray:
    """Angles (rad) that sample a hole's polygon and its square cell exactly (every vertex of
    both), with one extra point between neighbours."""
    corners = [math.pi / 4 + k * math.pi / 2 for k in range(4)]
    vertices = [math.pi / n + 2 * math.pi * k / n for k in range(n)]
    base = sorted({round(a % (2 * math.pi), 12) for a in corners + vertices})
    out = []
    for a, b in zip(base, [*base[1:], base[0] + 2 * math.pi], strict=True):
        out += [a, (a + b) / 2]
    return np.array(out)


def _polygon(angles: FloatArray, inradius: float, n: int) -> FloatArray:
    """Points (k, 2) of a regular ``n``-gon with flats normal to ``360 i / n`` deg."""
    step = 2 * math.pi / n
    nearest = np.round(angles / step) * step
    radius = inradius / np.cos(angles - nearest)
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])


def _square(angles: FloatArray, half: float) -> FloatArray:
    radius = half / np.maximum(np.abs(np.cos(angles)), np.abs(np.sin(angles)))
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])


class _MeshBuilder:
    def __init__(self) -> None:
        self.vertices: list[tuple[float, float, float]] = []
        self.faces: list[tuple[int, int, int]] = []

    def add(self, points: FloatArray) -> list[int]:
        start = len(self.vertices)
        self.vertices += [(float(p[0]), float(p[1]), float(p[2])) for p in points]
        return list(range(start, start + len(points)))

    def quad(self, a: int, b: int, c: int, d: int) -> None:
        """Quad a-b-c-d, counter-clockwise seen from the side its normal points to."""
        self.faces += [(a, b, c), (a, c, d)]

    def strip(self, ring_a: list[int], ring_b: list[int]) -> None:
        """Quads between two closed rings sampled at the same (increasing) angles."""
        k = len(ring_a)
        for j in range(k):
            j1 = (j + 1) % k
            self.quad(ring_a[j], ring_a[j1], ring_b[j1], ring_b[j])


def faceplate_mesh(fp: FaceplateSettings) -> tuple[FloatArray, np.ndarray]:
    """The plate's surface as triangles in the faceplate frame: vertices (V, 3) m and faces
    (F, 3) indices, wound counter-clockwise seen from outside (normals point out of the
    material): top face with the hole openings, chamfers, hole walls, the four sides and the
    bottom (a through hole has no floor: the table closes it)."""
    mb = _MeshBuilder()
    t = fp.thickness_m
    for x0, x1, y0, y1 in _plain_rectangles(fp):
        top = mb.add(np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]]))
        mb.quad(*top)
        bottom = mb.add(np.array([[x0, y0, -t], [x0, y1, -t], [x1, y1, -t], [x1, y0, -t]]))
        mb.quad(*bottom)
    for hole in fp.holes.values():
        n = sides_of(hole, fp.round_sides)
        ang = _ring_angles(n)
        centre = np.asarray(hole.center_xy_m)
        r_in, c = hole.size_m / 2, hole.chamfer_m
        s = cell_half_size_m(hole)

        def ring(xy: FloatArray, z: float, centre: FloatArray = centre) -> list[int]:
            pts = np.column_stack([xy + centre, np.full(len(xy), z)])
            return mb.add(pts)

        cell_top, open_top = ring(_square(ang, s), 0.0), ring(_polygon(ang, r_in + c, n), 0.0)
        mb.strip(cell_top, open_top)
        if c > 0:
            wall_top = ring(_polygon(ang, r_in, n), -c)
            mb.strip(open_top, wall_top)
        else:
            wall_top = open_top
        wall_bottom = ring(_polygon(ang, r_in, n), -t)
        mb.strip(wall_top, wall_bottom)
        cell_bottom = ring(_square(ang, s), -t)
        mb.strip(wall_bottom, cell_bottom)
    lx, ly = fp.size_m[0] / 2, fp.size_m[1] / 2
    corners = [(-lx, -ly), (lx, -ly), (lx, ly), (-lx, ly)]
    for (xa, ya), (xb, yb) in zip(corners, corners[1:] + corners[:1], strict=True):
        side = mb.add(np.array([[xa, ya, -t], [xb, yb, -t], [xb, yb, 0.0], [xa, ya, 0.0]]))
        mb.quad(*side)
    return np.array(mb.vertices), np.array(mb.faces, dtype=np.int64)


def mesh_obj_text(vertices: FloatArray, faces: np.ndarray, both_sides: bool = False, comment: str = "") -> str:
    """Wavefront OBJ text (``v`` and ``f`` lines, 1-based), metres. ``both_sides`` also writes
    every face with the opposite winding (a renderer that culls back faces then shows it from
    either side)."""
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in vertices]
    for a, b, c in faces:
        lines.append(f"f {a + 1} {b + 1} {c + 1}")
        if both_sides:
            lines.append(f"f {a + 1} {c + 1} {b + 1}")
    return "\n".join(lines) + "\n"


def faceplate_obj_text(fp: FaceplateSettings) -> str:
    """The part model file: the faceplate's mesh as OBJ in the faceplate frame (metres)."""
    v, f = faceplate_mesh(fp)
    holes = ", ".join(f"{name} {h.shape} {h.size_m * 1000:g} mm at ({h.center_xy_m[0] * 1000:g}, "
                      f"{h.center_xy_m[1] * 1000:g}) mm" for name, h in fp.holes.items())
    comment = (f"Cranfield faceplate {fp.size_m[0] * 1000:g} x {fp.size_m[1] * 1000:g} x {fp.thickness_m * 1000:g} mm, "
               f"faceplate frame (origin at the top face centre, z up), metres\nholes: {holes}")
    return mesh_obj_text(v, f, comment=comment)
