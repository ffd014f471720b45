"""Builds the PyBullet world of the peg-in-hole table: the UR5 with the peg tool, the table,
the faceplate. The PyBullet world frame is the robot ``base`` frame (as in the EV cell).

Generated URDFs and meshes go to the hardware cache dir, named by content hash; their paths
are kept on the :class:`PihScene` so a viewer can show the same models.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from hardware.assets import ur5_urdf_text_resolved, write_cached
from hardware.sim.config import CellConfig
from hardware.sim.pih.faceplate import faceplate_boxes, faceplate_mesh, mesh_obj_text
from hardware.sim.pih.scenario import PihScenario
from hardware.sim.pih.tool import tool_links_joints
from hardware.sim.scene import ARM_JOINTS, ROBOT_BASE_Q_XYZW
from hardware.sim.urdf import Link, Shape, robot_xml
from hardware.transforms import pos_quat_from_pose

FACEPLATE_RGBA = (0.72, 0.74, 0.78, 1.0)
TABLE_RGBA = (0.45, 0.36, 0.28, 1.0)
TABLE_SIZE_M = (1.4, 1.2, 0.04)
TABLE_CENTRE_XY_M = (0.35, 0.0)


@dataclass
class PihScene:
    """Ids and files of a built peg-in-hole table."""

    client: int
    robot: int
    faceplate: int
    table: int
    robot_joints: dict[str, int]
    robot_links: dict[str, int]
    arm_ids: list[int]
    robot_urdf_path: Path
    display_urdf_path: Path
    faceplate_urdf_path: Path
    table_urdf_path: Path


def robot_urdf_text(cfg: CellConfig, grasp2mount: np.ndarray, low_poly: bool = True) -> str:
    """The UR5 URDF (absolute mesh paths) with the peg tool appended below ``tool0``."""
    links, joints = tool_links_joints(cfg, grasp2mount)
    extra = "".join(lk.xml() for lk in links) + "".join(j.xml() for j in joints)
    text = ur5_urdf_text_resolved()
    if low_poly:
        text = re.sub(r"/visual/(\w+)\.dae", r"/collision/\1.stl", text)
    cut = text.rindex("</robot>")
    return text[:cut] + extra + "\n" + text[cut:]


def faceplate_urdf_text(cfg: CellConfig, mesh_path: str) -> str:
    """URDF of the faceplate: collision boxes, one visual mesh (drawn from both sides)."""
    fp = cfg.peg_in_hole.faceplate
    shapes = [Shape("box", b.box2faceplate, b.size_m, rgba=FACEPLATE_RGBA, visual=False)
              for b in faceplate_boxes(fp)]
    shapes.append(Shape("mesh", np.eye(4), filename=mesh_path, rgba=FACEPLATE_RGBA, collide=False))
    return robot_xml("cranfield_faceplate", [Link("faceplate", 0.0, None, (0, 0, 0), shapes)], [])


def table_urdf_text() -> str:
    """URDF of the table: one box whose top face is the link origin's z = 0 plane."""
    box = Shape("box", np.array([[1, 0, 0, TABLE_CENTRE_XY_M[0]], [0, 1, 0, TABLE_CENTRE_XY_M[1]],
                                 [0, 0, 1, -TABLE_SIZE_M[2] / 2], [0, 0, 0, 1.0]]), TABLE_SIZE_M, rgba=TABLE_RGBA)
    return robot_xml("table", [Link("table", 0.0, None, (0, 0, 0), [box])], [])


def _link_maps(client: int, body: int) -> tuple[dict[str, int], dict[str, int]]:
    joints, links = {}, {}
    for j in range(p.getNumJoints(body, physicsClientId=client)):
        info = p.getJointInfo(body, j, physicsClientId=client)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    return joints, links


def build_pih_scene(cfg: CellConfig, scenario: PihScenario) -> PihScene:
    """Connect a DIRECT PyBullet client and load the table. Blocks ~0.5-1 s."""
    pih = cfg.peg_in_hole
    client = p.connect(p.DIRECT)
    p.resetSimulation(physicsClientId=client)
    p.setGravity(0, 0, -cfg.physics.gravity_mps2, physicsClientId=client)
    p.setPhysicsEngineParameter(fixedTimeStep=1.0 / cfg.physics.rate_hz,
                                numSolverIterations=cfg.physics.solver_iterations,
                                numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=client)
    robot_path = write_cached("pih_robot", ".urdf", robot_urdf_text(cfg, scenario.grasp2mount).encode())
    display_path = write_cached("pih_robot_display", ".urdf",
                                robot_urdf_text(cfg, scenario.grasp2mount, False).encode())
    # implicit cylinders: a URDF cylinder otherwise becomes a convex hull with a collision margin
    # of about a millimetre, which does not fit a 0.3 mm clearance
    robot = p.loadURDF(str(robot_path), useFixedBase=True, baseOrientation=ROBOT_BASE_Q_XYZW,
                       flags=p.URDF_USE_INERTIA_FROM_FILE | p.URDF_USE_IMPLICIT_CYLINDER, physicsClientId=client)
    joints, links = _link_maps(client, robot)
    vertices, faces = faceplate_mesh(pih.faceplate)
    mesh = write_cached("faceplate", ".obj", mesh_obj_text(vertices, faces, both_sides=True).encode())
    plate_path = write_cached("faceplate", ".urdf", faceplate_urdf_text(cfg, str(mesh)).encode())
    pos, q_xyzw = pos_quat_from_pose(scenario.faceplate2base)
    plate = p.loadURDF(str(plate_path), pos.tolist(), q_xyzw.tolist(), useFixedBase=True, physicsClientId=client)
    table_path = write_cached("table", ".urdf", table_urdf_text().encode())
    table = p.loadURDF(str(table_path), [0.0, 0.0, pih.table_top_z_m], useFixedBase=True, physicsClientId=client)
    p.changeDynamics(plate, -1, lateralFriction=pih.faceplate.friction, physicsClientId=client)
    p.changeDynamics(table, -1, lateralFriction=pih.faceplate.friction, physicsClientId=client)
    p.changeDynamics(robot, links["peg"], lateralFriction=pih.peg.friction, physicsClientId=client)
    return PihScene(client, robot, plate, table, joints, links, [joints[n] for n in ARM_JOINTS],
                    robot_path, display_path, plate_path, table_path)
