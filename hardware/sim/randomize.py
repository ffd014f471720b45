"""Turns a :class:`CellConfig` and a seed into one concrete :class:`Scenario`.

All random draws come from ``numpy.random.default_rng(seed)`` in a fixed order (drawn even
when randomization is off, then scaled by zero), so one seed gives one scene, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hardware.sim.config import CellConfig, PoseSettings
from hardware.transforms import FloatArray, pose_from_pos_rotmat, pose_from_pos_rpy

#: Port axes in ``base`` for zero yaw/tilt/roll: x right (-y base), y down (-z), z = +x base.
PORT_ROT0 = np.column_stack([(0.0, -1.0, 0.0), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0)])


def pose_from_settings(pose: PoseSettings) -> FloatArray:
    """4x4 pose from a :class:`PoseSettings` (metres, degrees)."""
    return pose_from_pos_rpy(pose.xyz_m, np.radians(pose.rpy_deg))


def port2base_from(position_m: tuple[float, float, float], yaw_deg: float, tilt_deg: float,
                   roll_deg: float) -> FloatArray:
    """Port pose in ``base``: ``Rz_base(yaw) @ PORT_ROT0 @ Rx_port(-tilt) @ Rz_port(roll)``;
    positive tilt makes the face look upward (the socket axis points down into the car)."""
    rot = (Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix() @ PORT_ROT0
           @ Rotation.from_euler("x", -tilt_deg, degrees=True).as_matrix()
           @ Rotation.from_euler("z", roll_deg, degrees=True).as_matrix())
    return pose_from_pos_rotmat(position_m, rot)


@dataclass(frozen=True)
class Scenario:
    """The concrete values one run uses (units in the names; poses (4, 4) in metres)."""

    seed: int
    port2base: FloatArray
    detent_torque_nm: float
    cover_friction: float
    cover_damping_nms: float
    ft_bias: FloatArray  # (6,) N and N m
    ft_noise_force_std_n: float
    ft_noise_torque_std_nm: float
    camera_noise_std_dn: float
    light_ambient: float
    light_diffuse: float
    light_specular: float
    camera2flange: FloatArray
    board2base: FloatArray


def make_scenario(cfg: CellConfig, seed: int) -> Scenario:
    """Draw the scenario of ``seed`` (see module docstring)."""
    rng = np.random.default_rng(seed)
    rz = cfg.randomization
    on = 1.0 if rz.enabled else 0.0

    def u(n: int | None = None) -> FloatArray | float:
        return on * rng.uniform(-1.0, 1.0, n) if n else on * float(rng.uniform(-1.0, 1.0))

    pos_off = np.asarray(u(3)) * rz.port_position_m
    yaw_off, roll_off = float(u()) * rz.port_orientation_deg, float(u()) * rz.port_orientation_deg
    tilt_off = float(u()) * rz.cover_tilt_deg
    pt = cfg.port
    port2base = port2base_from(tuple(np.asarray(pt.position_m) + pos_off), pt.yaw_deg + yaw_off,
                               pt.tilt_deg + tilt_off, pt.roll_deg + roll_off)
    detent = cfg.cover.detent_torque_nm * (1.0 + float(u()) * rz.detent_rel)
    friction = cfg.cover.friction * (1.0 + float(u()) * rz.cover_friction_rel)
    bias = np.concatenate([cfg.ft.bias_force_n, cfg.ft.bias_torque_nm]).astype(float)
    bias[:3] += np.asarray(u(3)) * rz.ft_bias_force_n
    bias[3:] += np.asarray(u(3)) * rz.ft_bias_torque_nm
    ft_noise = 1.0 + float(u()) * rz.ft_noise_rel
    cam_noise = cfg.camera.noise_std_dn * (1.0 + float(u()) * rz.camera_noise_rel)
    light = [min(1.0, v * (1.0 + float(u()) * rz.light_rel)) for v in
             (cfg.camera.light_ambient, cfg.camera.light_diffuse, cfg.camera.light_specular)]
    mount_pos = np.asarray(u(3)) * rz.camera_mount_position_m
    mount_rot = np.asarray(u(3)) * math.radians(rz.camera_mount_orientation_deg)
    camera2flange = pose_from_settings(cfg.camera.camera2flange)
    delta = pose_from_pos_rotmat(mount_pos, Rotation.from_rotvec(mount_rot).as_matrix())
    camera2flange = camera2flange @ delta
    return Scenario(
        seed=seed, port2base=port2base, detent_torque_nm=detent, cover_friction=friction,
        cover_damping_nms=cfg.cover.damping_nms, ft_bias=bias,
        ft_noise_force_std_n=cfg.ft.noise_force_std_n * ft_noise,
        ft_noise_torque_std_nm=cfg.ft.noise_torque_std_nm * ft_noise,
        camera_noise_std_dn=cam_noise, light_ambient=light[0], light_diffuse=light[1],
        light_specular=light[2], camera2flange=camera2flange,
        board2base=pose_from_settings(cfg.chessboard.board2base),
    )
