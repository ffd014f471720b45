"""The peg-in-hole tool on the UR5 flange: the F/T sensor of the EV cell, a gripper body, a
compliant grasp and the peg (TCP at its tip), held with a grasp error.

Chain (flange = ``tool0``, z out of the flange)::

    tool0 -[ft_joint, fixed, F/T sensing]-> ft_sensor (+ gripper body, visual)
          -[mount_x, mount_y, mount_z: prismatic]-[mount_rx, mount_ry: revolute]-> peg_mount
          -[grasp_joint, fixed: the grasp error]-> peg -[tcp_joint, fixed]-> tcp (true peg tip)

The mount joints are the EV cell's spring-dampers (:class:`hardware.sim.tool.CompliantTool`
drives them; joint names are shared) with the gripper's stiffness, at the nominal centre of
the peg. The robot's TCP is the *nominal* tip (``tcp2flange``); the ``tcp`` link is the true
tip, which the grasp error moves by up to about a millimetre and a degree.
"""

from __future__ import annotations

import math

import numpy as np

from hardware.sim.config import CellConfig, MountSettings, PlugSettings, SocketSettings
from hardware.sim.pih.config import PegInHoleSettings
from hardware.sim.tool import MOUNT_BASE_Z_M, MOUNT_JOINTS, SENSOR_COM_Z_M, SENSOR_HEIGHT_M, SENSOR_RADIUS_M
from hardware.sim.urdf import Joint, Link, Shape, box_inertia, cylinder_inertia, np_pose
from hardware.transforms import FloatArray, translation

_SMALL_MASS_KG = 0.005
_SMALL_INERTIA = (1e-6, 1e-6, 1e-6)
PEG_RGBA = (0.78, 0.74, 0.62, 1.0)


def peg_base_z_m(pih: PegInHoleSettings) -> float:
    """Where the peg's upper end sits on the flange axis (nominal grasp), m from the flange."""
    return MOUNT_BASE_Z_M + pih.gripper.body_length_m


def tcp2flange_nominal(pih: PegInHoleSettings) -> FloatArray:
    """The nominal TCP (peg tip, exact grasp, mount undeflected) in the flange frame, (4, 4)."""
    return translation(z_m=peg_base_z_m(pih) + pih.peg.length_m)


def tool_config(cfg: CellConfig) -> CellConfig:
    """The cell config as :class:`~hardware.sim.tool.CompliantTool` reads it for the peg tool:
    the gripper's springs as the mount, the peg (with the gripper body) as the plug, so the
    nominal TCP and the spring dampers match this tool."""
    pih = cfg.peg_in_hole
    g = pih.gripper
    mount = MountSettings.model_validate({
        "lateral_stiffness_npm": g.lateral_stiffness_npm, "axial_stiffness_npm": g.axial_stiffness_npm,
        "tilt_stiffness_nmprad": g.tilt_stiffness_nmprad, "damping_ratio": g.damping_ratio,
        "lateral_travel_m": g.lateral_travel_m, "axial_travel_m": g.axial_travel_m,
        "tilt_travel_deg": g.tilt_travel_deg})
    plug = PlugSettings.model_validate({"length_m": g.body_length_m + pih.peg.length_m, "mass_kg": pih.peg.mass_kg,
                                        "friction": pih.peg.friction})
    socket = SocketSettings.model_validate({"plug_shape": pih.peg.shape, "plug_diameter_m": pih.peg.width_m})
    return cfg.model_copy(update={"mount": mount, "plug": plug, "socket": socket})


def tool_links_joints(cfg: CellConfig, grasp2mount: FloatArray) -> tuple[list[Link], list[Joint]]:
    """Links and joints to append to the UR5 URDF below ``tool0``; ``grasp2mount`` (4, 4) is
    the peg's centre in the nominal grasp frame (identity = an exact grasp)."""
    pih = cfg.peg_in_hole
    peg, g = pih.peg, pih.gripper
    body_z = MOUNT_BASE_Z_M + g.body_length_m / 2
    sensor_shapes = [
        Shape("cylinder", np_pose(None, (0, 0, SENSOR_HEIGHT_M / 2)), (SENSOR_RADIUS_M, SENSOR_HEIGHT_M),
              rgba=(0.7, 0.7, 0.72, 1.0)),
        Shape("box", np_pose(None, (0, 0, (SENSOR_HEIGHT_M + MOUNT_BASE_Z_M) / 2)),
              (0.04, 0.04, MOUNT_BASE_Z_M - SENSOR_HEIGHT_M - 0.001), rgba=(0.2, 0.2, 0.22, 1.0)),
    ]
    if g.body_length_m > 0:
        sensor_shapes.append(Shape("box", np_pose(None, (0, 0, body_z)), (0.07, 0.05, g.body_length_m),
                                   rgba=(0.25, 0.3, 0.4, 1.0), collide=False))
        for k in range(3):  # three fingers around the peg's upper end (visual)
            a = 2 * math.pi * k / 3
            r = peg.width_m / 2 + 0.006
            sensor_shapes.append(Shape("box", np_pose(None, (r * math.cos(a), r * math.sin(a),
                                                             peg_base_z_m(pih) + 0.012)),
                                       (0.01, 0.01, 0.03), rgba=(0.3, 0.35, 0.45, 1.0), collide=False))
    sensor_mass = cfg.ft.sensor_mass_kg
    sensor = Link("ft_sensor", sensor_mass, np_pose(None, (0, 0, SENSOR_COM_Z_M)),
                  cylinder_inertia(sensor_mass, SENSOR_RADIUS_M, 0.05), sensor_shapes)
    half = peg.length_m / 2
    if peg.shape == "square":
        shape = Shape("box", np.eye(4), (peg.square_side_m, peg.square_side_m, peg.length_m), rgba=PEG_RGBA)
        inertia = box_inertia(peg.mass_kg, (peg.square_side_m, peg.square_side_m, peg.length_m))
    else:
        shape = Shape("cylinder", np.eye(4), (peg.round_diameter_m / 2, peg.length_m), rgba=PEG_RGBA)
        inertia = cylinder_inertia(peg.mass_kg, peg.round_diameter_m / 2, peg.length_m)
    peg_link = Link("peg", peg.mass_kg, None, inertia, [shape])
    small = [Link(f"{n}_link", _SMALL_MASS_KG, None, _SMALL_INERTIA) for n in MOUNT_JOINTS[:-1]]
    peg_mount = Link("peg_mount", _SMALL_MASS_KG, None, _SMALL_INERTIA)
    tcp = Link("tcp", 1e-4, None, (1e-9, 1e-9, 1e-9))
    lat, ax, tilt = g.lateral_travel_m, g.axial_travel_m, math.radians(g.tilt_travel_deg)
    chain = ["ft_sensor", *(lk.name for lk in small), "peg_mount"]
    axes = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0), (0, 1, 0)]
    travel = [lat, lat, ax, tilt, tilt]
    joints = [Joint("ft_joint", "fixed", "tool0", "ft_sensor")]
    for i, name in enumerate(MOUNT_JOINTS):
        kind = "prismatic" if i < 3 else "revolute"
        origin = translation(z_m=peg_base_z_m(pih) + half) if i == 0 else None
        joints.append(Joint(name, kind, chain[i], chain[i + 1], origin, axes[i], (-travel[i], travel[i])))
    joints.append(Joint("grasp_joint", "fixed", "peg_mount", "peg", np.asarray(grasp2mount, float)))
    joints.append(Joint("tcp_joint", "fixed", "peg", "tcp", translation(z_m=half)))
    return [sensor, *small, peg_mount, peg_link, tcp], joints
