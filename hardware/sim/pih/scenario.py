"""Turns the peg-in-hole settings and a seed into one concrete :class:`PihScenario`.

Every draw comes from ``numpy.random.default_rng(seed)`` in a fixed order, drawn even when
randomization is off (then scaled by zero): one seed gives one scene, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hardware.sim.config import CellConfig
from hardware.transforms import FloatArray, pose_from_pos_rotmat


@dataclass(frozen=True)
class PihScenario:
    """The concrete values of one run (units in the names; poses (4, 4) in metres).

    Attributes:
        faceplate2base: the faceplate frame (top face centre, z up) on the table.
        grasp2mount: the peg's centre in the nominal grasp frame (the grasp error).
        ft_bias: (6,) F/T bias, N and N m.
        ft_noise_force_std_n, ft_noise_torque_std_nm: F/T noise per reading.
        depth_noise_scale: factor on the depth camera's noise std.
        camera_calibration_error: the calibrated camera pose in the true camera frame, i.e.
            ``camera2base_calibrated = camera2base_true @ camera_calibration_error``.
        depth_scale: measured depth = true depth * this (a systematic scale error).
    """

    seed: int
    faceplate2base: FloatArray
    grasp2mount: FloatArray
    ft_bias: FloatArray
    ft_noise_force_std_n: float
    ft_noise_torque_std_nm: float
    depth_noise_scale: float
    camera_calibration_error: FloatArray
    depth_scale: float

    @property
    def grasp_error_mm_deg(self) -> tuple[float, float]:
        """Size of the grasp error: offset of the peg centre (mm) and tilt (deg)."""
        return (float(np.linalg.norm(self.grasp2mount[:3, 3])) * 1000,
                math.degrees(Rotation.from_matrix(self.grasp2mount[:3, :3]).magnitude()))


def make_pih_scenario(cfg: CellConfig, seed: int) -> PihScenario:
    """Draw the scenario of ``seed`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    pih = cfg.peg_in_hole
    rz = pih.randomization
    on = 1.0 if rz.enabled else 0.0

    def u(n: int) -> FloatArray:
        return on * rng.uniform(-1.0, 1.0, n)

    fp = pih.faceplate
    xy = np.asarray(fp.position_m) + u(2) * rz.faceplate_position_m
    yaw = math.radians(fp.yaw_deg + float(u(1)[0]) * rz.faceplate_yaw_deg)
    faceplate2base = pose_from_pos_rotmat((xy[0], xy[1], pih.table_top_z_m + fp.thickness_m),
                                          Rotation.from_euler("z", yaw).as_matrix())
    grasp_pos = u(3) * rz.grasp_position_m
    grasp_rot = Rotation.from_rotvec(u(3) * math.radians(rz.grasp_orientation_deg)).as_matrix()
    bias = np.concatenate([cfg.ft.bias_force_n, cfg.ft.bias_torque_nm]).astype(float)
    bias[:3] += u(3) * rz.ft_bias_force_n
    bias[3:] += u(3) * rz.ft_bias_torque_nm
    ft_noise = 1.0 + float(u(1)[0]) * rz.ft_noise_rel
    depth_noise = 1.0 + float(u(1)[0]) * rz.depth_noise_rel
    cal_pos = u(3) * rz.camera_calibration_position_m
    cal_rot = Rotation.from_rotvec(u(3) * math.radians(rz.camera_calibration_orientation_deg)).as_matrix()
    depth_scale = 1.0 + float(u(1)[0]) * rz.depth_scale_rel
    return PihScenario(seed=seed, faceplate2base=faceplate2base,
                       grasp2mount=pose_from_pos_rotmat(grasp_pos, grasp_rot), ft_bias=bias,
                       ft_noise_force_std_n=cfg.ft.noise_force_std_n * ft_noise,
                       ft_noise_torque_std_nm=cfg.ft.noise_torque_std_nm * ft_noise,
                       depth_noise_scale=depth_noise,
                       camera_calibration_error=pose_from_pos_rotmat(cal_pos, cal_rot), depth_scale=depth_scale)
