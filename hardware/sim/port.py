"""The charging port: housing with a socket hole built from convex boxes, and the swivel
cover with its bistable detent.

Port frame (``port``): origin at the centre of the socket opening on the housing face, z into
the socket (the insertion direction), x to the right and y down as seen from the robot.

Housing, per polygon side i (``sides`` of them, side normals at angles ``360 i / sides``):
a face-ring box (z in [0, chamfer]), a chamfer box tilted 45 deg, and a wall box
(z in [chamfer, depth]); one seat box closes the bottom at z = depth. PyBullet collides
convex shapes only, so the hole is the intersection of the half-spaces the boxes leave free.
A car-body panel sits 20 mm behind the face.

Cover: a plate in front of the face (gap ``gap_m``) on a revolute pin at ``pivot_xy_m``, axis
+z. Positive angles swing its top to the right (+x). The detent is a PyBullet position motor
with a torque limit ``detent_torque_nm`` aiming at 0 deg below ``toggle_deg`` and at the open
stop above it, i.e. an over-centre spring: the cover stays closed or stays open.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from hardware.sim.config import CellConfig
from hardware.sim.urdf import Joint, Link, Shape, box_inertia, np_pose, robot_xml
from hardware.transforms import FloatArray

HOUSING_RGBA = (0.08, 0.08, 0.09, 1.0)
PANEL_RGBA = (0.55, 0.6, 0.68, 1.0)
COVER_RGBA = (0.15, 0.15, 0.17, 1.0)
PANEL_SETBACK_M = 0.02


def hole_inradius_m(cfg: CellConfig) -> float:
    """Inscribed radius of the polygonal hole (plug radius + radial clearance), m."""
    return cfg.socket.plug_diameter_m / 2 + cfg.socket.radial_clearance_m


def hole_sides(cfg: CellConfig) -> int:
    """Number of polygon sides of the hole (4 for a square plug)."""
    return 4 if cfg.socket.plug_shape == "square" else cfg.socket.sides


def _rot_z(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def housing_shapes(cfg: CellConfig, visual_mesh: str | None = None) -> list[Shape]:
    """Collision boxes of the housing in the port frame; with ``visual_mesh`` (an OBJ from
    :func:`housing_visual_obj`) the boxes are collision-only and the mesh is the visual."""
    sk = cfg.socket
    n = hole_sides(cfg)
    r_in = hole_inradius_m(cfg)
    c = sk.chamfer_m
    face_z = c if c > 0 else 0.003
    r_wall = r_in + 0.012
    r_face = sk.face_radius_m
    tan_half = math.tan(math.pi / n)
    shapes: list[Shape] = []
    for i in range(n):
        rot = _rot_z(2 * math.pi * i / n)  # local x = radial direction of side i
        radial, tang = rot[:, 0], rot[:, 1]
        # face ring: radial [r_in + c, r_face], z [0, face_z]
        r0 = r_in + c
        size = (r_face - r0, 2 * r_face * tan_half * 1.02, face_z)
        pos = radial * (r0 + size[0] / 2) + np.array([0, 0, face_z / 2])
        shapes.append(Shape("box", np_pose(rot, pos), size, rgba=HOUSING_RGBA))
        # wall: radial [r_in, r_wall], z [face_z, depth]
        size = (r_wall - r_in, 2 * r_wall * tan_half * 1.02, sk.depth_m - face_z)
        pos = radial * (r_in + size[0] / 2) + np.array([0, 0, face_z + size[2] / 2])
        shapes.append(Shape("box", np_pose(rot, pos), size, rgba=HOUSING_RGBA))
        if c > 0:
            # chamfer: face from (r_in + c, z=0) to (r_in, z=c), material behind it
            t = 0.004
            n_mat = (radial + np.array([0, 0, 1.0])) / math.sqrt(2)
            along = (-radial + np.array([0, 0, 1.0])) / math.sqrt(2)
            mid = radial * (r_in + c / 2) + np.array([0, 0, c / 2])
            rot_c = np.column_stack([along, -tang, n_mat])
            size = (c * math.sqrt(2), 2 * (r_in + c + t) * tan_half * 1.02, t)
            shapes.append(Shape("box", np_pose(rot_c, mid + n_mat * t / 2), size,
                                rgba=HOUSING_RGBA))
    if visual_mesh:
        for sh in shapes:
            sh.visual = False
        shapes.append(Shape("mesh", np.eye(4), filename=visual_mesh, rgba=HOUSING_RGBA,
                            collide=False))
    seat = 2 * r_wall * 1.05
    shapes.append(Shape("box", np_pose(None, (0, 0, sk.depth_m + 0.0025)), (seat, seat, 0.005),
                        rgba=(0.5, 0.45, 0.1, 1.0), visual=not visual_mesh))
    # car body panel behind the housing face: four plates around a square opening
    half_w, half_h, hole = 0.45, 0.35, r_face
    for sx in (-1, 1):
        shapes.append(Shape("box", np_pose(None, (sx * (hole + half_w) / 2,
                                                  0, PANEL_SETBACK_M + 0.005)),
                            (half_w - hole, 2 * half_h, 0.01), rgba=PANEL_RGBA))
        shapes.append(Shape("box", np_pose(None, (0, sx * (hole + half_h) / 2,
                                                  PANEL_SETBACK_M + 0.005)),
                            (2 * hole, half_h - hole, 0.01), rgba=PANEL_RGBA))
    # dark backing behind the panel opening (visual only)
    shapes.append(Shape("box", np_pose(None, (0, 0, PANEL_SETBACK_M + 0.03)), (0.2, 0.2, 0.002),
                        rgba=(0.05, 0.05, 0.06, 1.0), collide=False))
    return shapes


def housing_visual_obj(cfg: CellConfig, segments_per_side: int = 4) -> str:
    """OBJ text of the housing's visible surfaces in the port frame, drawn once each (the
    collision boxes overlap, which would triple TinyRenderer's fill cost): the face annulus
    (z = 0), the chamfer, the bore, the seat and the outer rim. Faces are emitted with both
    windings."""
    sk = cfg.socket
    n = hole_sides(cfg)
    r_in = hole_inradius_m(cfg)
    c = sk.chamfer_m
    m = n * segments_per_side
    ang = np.linspace(0.0, 2 * np.pi, m, endpoint=False) + np.pi / n

    def polygon(inradius: float) -> FloatArray:
        # points on the polygon of the given inradius, sampled at the angles ``ang``
        side = np.floor((ang + np.pi / n) / (2 * np.pi / n)) * (2 * np.pi / n)
        radius = inradius / np.cos(ang - side)
        return np.column_stack([radius * np.cos(ang), radius * np.sin(ang)])

    rings = [  # (xy points, z)
        (np.column_stack([sk.face_radius_m * np.cos(ang), sk.face_radius_m * np.sin(ang)]),
         PANEL_SETBACK_M),
        (np.column_stack([sk.face_radius_m * np.cos(ang), sk.face_radius_m * np.sin(ang)]), 0.0),
        (polygon(r_in + c), 0.0),
        (polygon(r_in), c),
        (polygon(r_in), sk.depth_m),
    ]
    lines = ["# housing visual"]
    for xy, z in rings:
        lines.extend(f"v {x:.6g} {y:.6g} {z:.6g}" for x, y in xy)
    lines.append(f"v 0 0 {sk.depth_m:.6g}")
    centre = len(rings) * m + 1
    faces = []
    for r in range(len(rings) - 1):
        for i in range(m):
            a, b = r * m + i + 1, r * m + (i + 1) % m + 1
            faces += [(a, b, b + m), (a, b + m, a + m)]
    last = (len(rings) - 1) * m
    faces += [(last + i + 1, last + (i + 1) % m + 1, centre) for i in range(m)]
    for f in faces:
        lines.append("f {} {} {}".format(*f))
        lines.append(f"f {f[0]} {f[2]} {f[1]}")
    return "\n".join(lines) + "\n"


def tcp2port_waypoints(cfg: CellConfig) -> dict[str, FloatArray]:
    """TCP poses (4, 4) in the port frame for the scripted mission in a nominal scene, TCP
    axes parallel to the port axes (z into the socket). ``tcp2base = port2base @ pose``.

    - ``survey``: 0.2 m in front of the socket on its axis; the tag is near the image centre.
    - ``approach``: on the touch line, 30 mm in front of the cover face.
    - ``touch``: the touch line ends 3 mm behind the cover face: run it as a guarded move
      (e.g. ``stop_on_force_n=5``) so it stops on contact; then press ~0.4 mm more (~10-15 N).
    - ``slide_end``: the touch point moved 40 mm to the right (+x) at the same depth; the
      cover passes its over-centre angle and snaps open when the plug backs off.
    - ``retract``: backed off 50 mm from the cover plane at ``slide_end``.
    - ``pre_insert``: 30 mm in front of the socket opening on its axis.
    - ``inserted``: the plug tip on the seat (depth ``socket.depth_m``).
    """
    cv = cfg.cover
    face_z = -(cv.gap_m + cv.thickness_m)
    touch_y = cv.pivot_xy_m[1] - 0.020  # 20 mm above the pin: the lever of the drag
    x0 = cv.pivot_xy_m[0]
    return {
        "survey": np_pose(None, (0.0, 0.0, -0.2)),
        "approach": np_pose(None, (x0, touch_y, face_z - 0.03)),
        "touch": np_pose(None, (x0, touch_y, face_z + 0.003)),
        "slide_end": np_pose(None, (x0 + 0.04, touch_y, face_z + 0.0004)),
        "retract": np_pose(None, (x0 + 0.04, touch_y, face_z - 0.05)),
        "pre_insert": np_pose(None, (0.0, 0.0, -0.03)),
        "inserted": np_pose(None, (0.0, 0.0, cfg.socket.depth_m)),
    }


def tag2cover_closed(cfg: CellConfig) -> FloatArray:
    """Tag frame (corner A) in the cover link frame (pin at origin, closed), shape (4, 4)."""
    cv, tg = cfg.cover, cfg.tag
    px, py = cv.pivot_xy_m
    front_z = -(cv.gap_m + cv.thickness_m) - 0.0002
    return np_pose(None, (tg.center_xy_m[0] - tg.size_m[0] / 2 - px,
                          tg.center_xy_m[1] - tg.size_m[1] / 2 - py, front_z))


def port_urdf_text(cfg: CellConfig, detent_torque_nm: float, tag_mesh_path: str,
                   housing_mesh_path: str | None = None) -> str:
    """URDF of the port: ``housing`` (fixed base), ``cover`` (revolute ``cover_hinge``) and
    ``tag`` (visual quad fixed to the cover)."""
    cv = cfg.cover
    w, up, down, th = cv.width_m, cv.length_up_m, cv.length_down_m, cv.thickness_m
    plate_size = (w, up + down, th)
    plate_pos = (0.0, (down - up) / 2, -(cv.gap_m + th / 2))
    cover = Link("cover", cv.mass_kg, np_pose(None, plate_pos), box_inertia(cv.mass_kg, plate_size),
                 [Shape("box", np_pose(None, plate_pos), plate_size, rgba=COVER_RGBA)])
    tag = Link("tag", 1e-4, None, (1e-9, 1e-9, 1e-9),
               [Shape("mesh", np.eye(4), filename=tag_mesh_path, rgba=(1, 1, 1, 1),
                      collide=False)])
    links = [Link("housing", 0.0, None, (0, 0, 0), housing_shapes(cfg, housing_mesh_path)),
             cover, tag]
    hinge = Joint("cover_hinge", "revolute", "housing", "cover",
                  np_pose(None, (cv.pivot_xy_m[0], cv.pivot_xy_m[1], 0.0)), (0, 0, 1),
                  (0.0, math.radians(cv.open_deg)), effort=max(detent_torque_nm, 1e-3))
    tag_joint = Joint("tag_joint", "fixed", "cover", "tag", tag2cover_closed(cfg))
    return robot_xml("charging_port", links, [hinge, tag_joint])


class CoverDetent:
    """Runs the bistable detent of the cover hinge (call :meth:`update` once per controller
    cycle, 125 Hz).

    Args:
        client: PyBullet client id; body: port body id; joint: hinge joint index.
        torque_nm: detent torque limit, N m; toggle_rad, open_rad: over-centre and stop angles.
    """

    def __init__(self, client: int, body: int, joint: int, torque_nm: float,
                 toggle_rad: float, open_rad: float) -> None:
        self.client, self.body, self.joint = client, body, joint
        self.torque_nm, self.toggle_rad, self.open_rad = torque_nm, toggle_rad, open_rad
        self._target: float | None = None
        self._locked = False
        self.update()

    def lock(self, torque_nm: float) -> None:
        """Jam the hinge where it is: hold it with up to ``torque_nm`` (a fault)."""
        self._locked = True
        p.setJointMotorControl2(self.body, self.joint, p.POSITION_CONTROL, targetPosition=self.angle_rad(),
                                force=torque_nm, positionGain=1.0, velocityGain=1.0, physicsClientId=self.client)

    def break_hinge(self, torque_nm: float) -> None:
        """The open stop breaks (a fault): the hinge spring pulls the cover shut with up to
        ``torque_nm`` whatever its angle."""
        self._locked = True
        p.setJointMotorControl2(self.body, self.joint, p.POSITION_CONTROL, targetPosition=0.0, force=torque_nm,
                                positionGain=0.2, velocityGain=1.0, physicsClientId=self.client)

    def release(self) -> None:
        """End a :meth:`lock`: the detent acts again from the next :meth:`update`."""
        self._locked = False
        self._target = None

    def angle_rad(self) -> float:
        """Current cover angle, rad (0 closed)."""
        return float(p.getJointState(self.body, self.joint, physicsClientId=self.client)[0])

    def update(self) -> None:
        """Aim the detent motor at the closed or the open stop, whichever side we are on."""
        if self._locked:
            return
        target = 0.0 if self.angle_rad() < self.toggle_rad else self.open_rad
        if target != self._target:
            p.setJointMotorControl2(self.body, self.joint, p.POSITION_CONTROL,
                                    targetPosition=target, force=self.torque_nm,
                                    positionGain=0.2, velocityGain=1.0,
                                    physicsClientId=self.client)
            self._target = target
