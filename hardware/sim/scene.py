"""Builds the PyBullet world of the charging cell: UR5 + tool, port + cover + tag, optional
chessboard. The PyBullet world frame is the robot ``base`` frame.

Generated URDFs, meshes and textures go to the hardware cache dir
(:func:`hardware.assets.cache_dir`), named by content hash; their paths are kept on the
:class:`Scene` so an observer (e.g. Rerun) can log the same models.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from hardware.assets import ur5_urdf_text_resolved, write_cached
from hardware.sim import port as port_mod
from hardware.sim.config import CellConfig
from hardware.sim.randomize import Scenario
from hardware.sim.textures import (
    aruco_tag_image,
    chessboard_image,
    encode_png,
    tag_template_image,
)
from hardware.sim.tool import tool_links_joints
from hardware.sim.urdf import Link, Shape, np_pose, quad_obj_text, robot_xml
from hardware.transforms import FloatArray, pos_quat_from_pose

ARM_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint")
#: PyBullet base orientation that makes the URDF link ``base`` coincide with the world frame.
ROBOT_BASE_Q_XYZW = (0.0, 0.0, 1.0, 0.0)


@dataclass
class Scene:
    """Ids and files of a built cell."""

    client: int
    robot: int
    port: int
    chessboard: int | None
    robot_joints: dict[str, int]
    robot_links: dict[str, int]
    arm_ids: list[int]
    hinge_id: int
    tag_link_id: int
    robot_urdf_path: Path
    display_urdf_path: Path
    port_urdf_path: Path
    chessboard_urdf_path: Path | None
    tag_texture_path: Path


def robot_urdf_text(cfg: CellConfig, camera2flange: FloatArray, low_poly: bool = True) -> str:
    """The UR5 URDF (absolute mesh paths) with the tool chain appended below ``tool0``.

    ``low_poly``: draw the arm with its collision STL meshes instead of the detailed DAE
    visuals (about 10x fewer triangles: TinyRenderer frames get ~15 ms cheaper). The
    display copy (``low_poly=False``) is the one to log in a viewer."""
    links, joints = tool_links_joints(cfg, camera2flange)
    extra = "".join(lk.xml() for lk in links) + "".join(j.xml() for j in joints)
    text = ur5_urdf_text_resolved()
    if low_poly:
        text = re.sub(r"/visual/(\w+)\.dae", r"/collision/\1.stl", text)
    cut = text.rindex("</robot>")
    return text[:cut] + extra + "\n" + text[cut:]


def tag_image(cfg: CellConfig) -> np.ndarray:
    """The image printed on the tag (texture template or ArUco), row 0 along A-B."""
    tg = cfg.tag
    if tg.kind == "aruco":
        return aruco_tag_image(tg.aruco_id, tg.size_m, tg.texture_px_per_m)
    return tag_template_image(tg.texture_seed, tg.size_m, tg.texture_px_per_m)


def _chessboard_urdf(cfg: CellConfig, mesh_path: str) -> str:
    board = Link("board", 0.0, None, (0, 0, 0), [
        Shape("mesh", np.eye(4), filename=mesh_path, rgba=(1, 1, 1, 1), collide=False)])
    return robot_xml("chessboard", [board], [])


def chessboard_quad_origin_m(cfg: CellConfig) -> tuple[float, float]:
    """Offset (x, y) of the printed image's top-left corner from the first inner corner, m."""
    s = cfg.chessboard.square_m
    return (-2 * s, -2 * s)


def _link_maps(client: int, body: int) -> tuple[dict[str, int], dict[str, int]]:
    joints, links = {}, {}
    for j in range(p.getNumJoints(body, physicsClientId=client)):
        info = p.getJointInfo(body, j, physicsClientId=client)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    return joints, links


def build_scene(cfg: CellConfig, scenario: Scenario) -> Scene:
    """Connect a DIRECT PyBullet client and load the cell. Blocks ~0.5-1 s."""
    client = p.connect(p.DIRECT)
    p.resetSimulation(physicsClientId=client)
    p.setGravity(0, 0, -cfg.physics.gravity_mps2, physicsClientId=client)
    p.setPhysicsEngineParameter(fixedTimeStep=1.0 / cfg.physics.rate_hz,
                                numSolverIterations=cfg.physics.solver_iterations,
                                numSubSteps=0, deterministicOverlappingPairs=1,
                                physicsClientId=client)
    robot_path = write_cached("cell_robot", ".urdf",
                              robot_urdf_text(cfg, scenario.camera2flange).encode())
    display_path = write_cached("cell_robot_display", ".urdf",
                                robot_urdf_text(cfg, scenario.camera2flange, False).encode())
    # implicit cylinders: URDF cylinders otherwise become convex hulls with a collision margin
    # of about a millimetre, which does not fit a 0.4 mm clearance
    robot = p.loadURDF(str(robot_path), useFixedBase=True, baseOrientation=ROBOT_BASE_Q_XYZW,
                       flags=p.URDF_USE_INERTIA_FROM_FILE | p.URDF_USE_IMPLICIT_CYLINDER,
                       physicsClientId=client)
    joints, links = _link_maps(client, robot)
    # tag texture and quad mesh
    tg = cfg.tag
    tex_path = write_cached("tag", ".png", encode_png(tag_image(cfg)))
    tag_mesh = write_cached("tag_quad", ".obj", quad_obj_text(*tg.size_m).encode())
    housing_mesh = write_cached("housing", ".obj", port_mod.housing_visual_obj(cfg).encode())
    port_path = write_cached("cell_port", ".urdf", port_mod.port_urdf_text(
        cfg, scenario.detent_torque_nm, str(tag_mesh), str(housing_mesh)).encode())
    pos, q_xyzw = pos_quat_from_pose(scenario.port2base)
    port = p.loadURDF(str(port_path), pos.tolist(), q_xyzw.tolist(), useFixedBase=True,
                      flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
    pj, pl = _link_maps(client, port)
    tex = p.loadTexture(str(tex_path), physicsClientId=client)
    p.changeVisualShape(port, pl["tag"], textureUniqueId=tex, rgbaColor=[1, 1, 1, 1],
                        physicsClientId=client)
    hinge = pj["cover_hinge"]
    p.changeDynamics(port, hinge, jointDamping=scenario.cover_damping_nms,
                     lateralFriction=scenario.cover_friction, physicsClientId=client)
    p.changeDynamics(port, -1, lateralFriction=cfg.socket.friction, physicsClientId=client)
    p.changeDynamics(robot, links["plug"], lateralFriction=cfg.plug.friction,
                     physicsClientId=client)
    board, board_path = None, None
    if cfg.chessboard.enabled:
        cb = cfg.chessboard
        img = chessboard_image(cb.inner_corners, px_per_square=100)
        cols, rows = cb.inner_corners
        w_m, h_m = (cols + 3) * cb.square_m, (rows + 3) * cb.square_m
        mesh = write_cached("board_quad", ".obj", quad_obj_text(w_m, h_m).encode())
        board_path = write_cached("chessboard", ".urdf", _chessboard_urdf(cfg, str(mesh)).encode())
        ox, oy = chessboard_quad_origin_m(cfg)
        quad2base = scenario.board2base @ np_pose(None, (ox, oy, -0.0002))
        bpos, bq = pos_quat_from_pose(quad2base)
        board = p.loadURDF(str(board_path), bpos.tolist(), bq.tolist(), useFixedBase=True,
                           physicsClientId=client)
        btex = p.loadTexture(str(write_cached("chessboard", ".png", encode_png(img))),
                             physicsClientId=client)
        p.changeVisualShape(board, -1, textureUniqueId=btex, physicsClientId=client)
    return Scene(client, robot, port, board, joints, links, [joints[n] for n in ARM_JOINTS],
                 hinge, pl["tag"], robot_path, display_path, port_path, board_path, tex_path)
