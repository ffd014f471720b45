"""The peg-in-hole table: UR5 + F/T sensor + compliant grasp + peg over a table with a Cranfield
faceplate at a random pose, and a fixed depth camera. The executive's loop calls :meth:`step`.

Example::

    cfg = CellConfig.model_validate({"layout": "peg_in_hole", "peg_in_hole": {"peg": {"shape": "round"}}})
    cell = PegInHoleCell(cfg, seed=3, limits=SafetyLimits())
    frame = cell.robot.capture_depth()      # DepthFrame: metric depth, intrinsics, camera2base
    cell.robot.move_linear(target_tcp2base, 0.05, 0.5)
    while cell.robot.state().motion is MotionStatus.MOVING:
        cell.step(0.008)
    truth = cell.truth()                    # ground truth, for tests and recordings only

The robot is the EV cell's :class:`~hardware.sim.controller.SimRobot` (same motion engine,
limits, F/T model) with the peg tool, plus :meth:`PihSimRobot.capture_depth`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p

from hardware.capabilities import DepthFrame
from hardware.errors import HardwareError, HardwareFault
from hardware.interface import CameraFrame, CameraIntrinsics, MotionStatus, SafetyLimits
from hardware.kinematics import Ur5Kinematics
from hardware.sim import camera as cam
from hardware.sim.config import CellConfig
from hardware.sim.controller import SimRobot
from hardware.sim.pih import depth as dcam
from hardware.sim.pih.faceplate import hole2faceplate
from hardware.sim.pih.scenario import PihScenario, make_pih_scenario
from hardware.sim.pih.scene import build_pih_scene
from hardware.sim.pih.tool import tcp2flange_nominal, tool_config
from hardware.sim.tool import MOUNT_JOINTS, CompliantTool
from hardware.transforms import FloatArray, invert, pose_from_pos_quat

SETTLE_S = 0.3


@dataclass(frozen=True)
class PihTruth:
    """Ground truth of the table (tests and recordings only, never skills). Poses (4, 4), m.

    Attributes:
        time_s: simulated time, s.
        faceplate2base: the faceplate frame (top face centre, z up).
        holes2base: every hole's frame (opening centre, z into the hole), by name.
        hole: the hole nearest to the peg tip (in the plate's plane).
        tcp_true2base: the true peg tip (grasp error and mount deflection included).
        grasp2mount: the grasp error (peg centre in the nominal grasp frame).
        insertion_depth_m: true tip below the top face along the hole axis, m (< 0: above).
        lateral_offset_m: true tip distance from the hole axis, m.
        tilt_deg: angle between the peg axis and the hole axis, deg.
        seated: tip within 1 mm of the hole's bottom (the table) and inside the hole.
        contact_force_base: total force of the plate and the table on the peg, (3,) N in base.
    """

    time_s: float
    faceplate2base: FloatArray
    holes2base: dict[str, FloatArray]
    hole: str
    tcp_true2base: FloatArray
    grasp2mount: FloatArray
    insertion_depth_m: float
    lateral_offset_m: float
    tilt_deg: float
    seated: bool
    contact_force_base: FloatArray


class PihSimRobot(SimRobot):
    """The UR5 of the peg-in-hole table: :class:`SimRobot` plus the fixed depth camera
    (:class:`hardware.capabilities.DepthCamera`). ``capture()`` returns that camera's colour
    image (there is no wrist camera on this tool)."""

    def __init__(self, *args: Any, depth_fn: Callable[[], DepthFrame], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._depth_fn = depth_fn

    def capture_depth(self) -> DepthFrame:
        """A depth frame now (renders: wall time only). Blocks ~0.1 s."""
        return self._depth_fn()


class PegInHoleCell:
    """The PyBullet peg-in-hole table.

    Args:
        config: the cell settings (``layout`` may be anything; ``peg_in_hole``, ``physics`` and
            ``ft`` are used); default: the nominal table with the round peg.
        seed: seed of every random draw (placement, grasp error, F/T and depth noise).
        limits: safety limits the robot enforces.

    Blocks ~1 s on construction (URDF loading and a 0.3 s settling run before ``t = 0``).
    """

    def __init__(self, config: CellConfig | None = None, seed: int = 0, limits: SafetyLimits | None = None) -> None:
        self.config = config or CellConfig.model_validate({"layout": "peg_in_hole"})
        self.seed = seed
        self.limits = limits or SafetyLimits()
        cfg, pih = self.config, self.config.peg_in_hole
        self.scenario: PihScenario = make_pih_scenario(cfg, seed)
        ft_rng, depth_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
        self._depth_rng = depth_rng
        self.scene = build_pih_scene(cfg, self.scenario)
        sc = self.scene
        self.physics_dt_s = 1.0 / cfg.physics.rate_hz
        for j, q in zip(sc.arm_ids, pih.home_q_rad, strict=True):
            p.resetJointState(sc.robot, j, q, physicsClientId=sc.client)
        self.kinematics = Ur5Kinematics(tcp2flange_nominal(pih))
        self.tool = CompliantTool(sc.client, sc.robot, sc.robot_joints, tool_config(cfg), self.scenario.ft_bias,
                                  self.physics_dt_s)
        self.depth_intrinsics = dcam.depth_intrinsics(pih.depth_camera)
        self.camera2base_true = dcam.camera2base_look_at(pih.depth_camera.position_m, pih.depth_camera.look_at_m)
        #: what the camera's calibration says (the true pose with the scenario's calibration error)
        self.camera2base = self.camera2base_true @ self.scenario.camera_calibration_error
        self.robot = PihSimRobot(
            sc.client, sc.robot, sc.arm_ids, self.tool, self.kinematics, self.limits, self.physics_dt_s,
            (self.scenario.ft_noise_force_std_n, self.scenario.ft_noise_torque_std_nm), ft_rng,
            self.capture_color, self.depth_intrinsics, (cfg.robot.position_gain, cfg.robot.velocity_gain),
            depth_fn=self.capture_depth)
        self._closed = False
        n_settle = round(SETTLE_S * cfg.physics.rate_hz)
        for _ in range(n_settle // 8):
            self.robot.control_tick(8, self._physics_step)
        self.robot.time_s = 0.0
        self.robot.engine.time_s = 0.0

    # ------------------------------------------------------------------ stepping
    @property
    def time_s(self) -> float:
        """Simulated time since the start, s."""
        return self.robot.time_s

    @property
    def display_urdf_path(self) -> Path:
        """The robot with its tool, detailed visuals (for a viewer)."""
        return self.scene.display_urdf_path

    def _physics_step(self) -> None:
        p.stepSimulation(physicsClientId=self.scene.client)

    def step(self, dt_s: float) -> None:
        """Advance by one control period ``dt_s`` (a whole number of physics periods). Blocks
        ~1-3 ms per 8 substeps (more in contact)."""
        if self._closed:
            raise HardwareFault("the cell is closed; expected step() before close()")
        n = dt_s * self.config.physics.rate_hz
        n_int = round(n)
        if n_int < 1 or abs(n - n_int) > 1e-6 * max(1.0, n):
            raise HardwareError(f"expected dt_s to be a whole multiple of the physics period "
                                f"{self.physics_dt_s:.6f} s, "
                                f"got {dt_s!r} s = {n:.3f} physics steps")
        self.robot.control_tick(n_int, self._physics_step)

    def run_until_settled(self, timeout_s: float = 30.0, dt_s: float = 0.008) -> MotionStatus:
        """Step while the robot moves (at most ``timeout_s`` simulated seconds). Blocking helper."""
        for _ in range(round(timeout_s / dt_s)):
            if self.robot.engine.status is not MotionStatus.MOVING:
                break
            self.step(dt_s)
        return self.robot.engine.status

    def run(self, duration_s: float, dt_s: float = 0.008) -> None:
        """Step for ``duration_s`` with control period ``dt_s`` (blocking helper)."""
        for _ in range(round(duration_s / dt_s)):
            self.step(dt_s)

    def close(self) -> None:
        """Disconnect PyBullet. Idempotent."""
        if not self._closed:
            p.disconnect(self.scene.client)
            self._closed = True

    def __enter__(self) -> PegInHoleCell:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ cameras
    def capture_depth(self) -> DepthFrame:
        """The depth camera's frame at the current simulated time (noise and dropouts applied)."""
        clean = dcam.render_depth_m(self.scene.client, self.depth_intrinsics, self.camera2base_true)
        clean *= np.float32(self.scenario.depth_scale)
        depth = dcam.add_sensor_effects(clean, self.config.peg_in_hole.depth_camera, self.scenario.depth_noise_scale,
                                        self._depth_rng)
        return DepthFrame(depth, self.depth_intrinsics, self.camera2base.copy(), self.time_s)

    def capture_color(self) -> CameraFrame:
        """The depth camera's colour image (TinyRenderer, no noise)."""
        intr: CameraIntrinsics = self.depth_intrinsics
        img = cam.render_rgb(self.scene.client, intr, self.camera2base_true, 0.05, 5.0, (0.3, 0.2, 1.0),
                             (0.6, 0.5, 0.05))
        return CameraFrame(img, intr, self.time_s)

    # ------------------------------------------------------------------ truth
    def _link_pose(self, body: int, link: int) -> FloatArray:
        st = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=self.scene.client)
        return pose_from_pos_quat(st[4], st[5])

    def holes2base(self) -> dict[str, FloatArray]:
        """Every hole frame in ``base`` (constant)."""
        fp = self.config.peg_in_hole.faceplate
        return {name: self.scenario.faceplate2base @ hole2faceplate(fp, name) for name in fp.holes}

    def joint_positions(self) -> dict[str, float]:
        """Angles (rad) / positions (m) of the arm and mount joints, by URDF joint name."""
        from hardware.sim.scene import ARM_JOINTS

        sc = self.scene
        return {n: float(p.getJointState(sc.robot, sc.robot_joints[n], physicsClientId=sc.client)[0])
                for n in (*ARM_JOINTS, *MOUNT_JOINTS)}

    def truth(self) -> PihTruth:
        """Ground truth now (see :class:`PihTruth`)."""
        sc, pih = self.scene, self.config.peg_in_hole
        tip = self._link_pose(sc.robot, sc.robot_links["tcp"])
        holes = self.holes2base()
        in_hole = {n: invert(h) @ tip for n, h in holes.items()}
        name = min(in_hole, key=lambda n: float(np.hypot(in_hole[n][0, 3], in_hole[n][1, 3])))
        rel = in_hole[name]
        depth = float(rel[2, 3])
        lateral = float(np.hypot(rel[0, 3], rel[1, 3]))
        tilt = math.degrees(math.acos(float(np.clip(rel[2, 2], -1.0, 1.0))))
        force = np.zeros(3)
        for body in (sc.faceplate, sc.table):
            for c in p.getContactPoints(sc.robot, body, physicsClientId=sc.client):
                force += c[9] * np.asarray(c[7]) + c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])
        hole = pih.faceplate.holes[name]
        seated = depth > pih.faceplate.thickness_m - 0.001 and lateral < hole.size_m / 2
        return PihTruth(time_s=self.time_s, faceplate2base=self.scenario.faceplate2base.copy(), holes2base=holes,
                        hole=name, tcp_true2base=tip, grasp2mount=self.scenario.grasp2mount.copy(),
                        insertion_depth_m=depth, lateral_offset_m=lateral, tilt_deg=tilt, seated=seated,
                        contact_force_base=force)
