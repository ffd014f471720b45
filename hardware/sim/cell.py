"""The simulated charging cell: UR5 + compliant plug + F/T + wrist camera in front of a
charging port with a swivel cover. The executive's control loop calls :meth:`step`.

Example::

    cell = ChargingCell(CellConfig(), seed=1, limits=SafetyLimits())
    cell.robot.move_linear(target_tcp2base, 0.05, 0.5)
    while cell.robot.state().motion is MotionStatus.MOVING:
        cell.step(0.008)   # one 125 Hz control period = 8 physics steps at 1 kHz
    truth = cell.truth()   # ground truth for tests and recordings, never for skills
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from hardware.capabilities import PendingFrame, ReadyFrame
from hardware.errors import HardwareError, HardwareFault
from hardware.interface import CameraFrame, CameraIntrinsics, MotionStatus, SafetyLimits
from hardware.kinematics import Ur5Kinematics
from hardware.sim import camera as cam
from hardware.sim.config import CellConfig
from hardware.sim.controller import SimRobot
from hardware.sim.faults import CellFaults
from hardware.sim.field import FieldEffects
from hardware.sim.port import CoverDetent, tag2cover_closed
from hardware.sim.randomize import Scenario, make_scenario, port2base_from
from hardware.sim.render import START_TIMEOUT_S as RENDER_TIMEOUT_S
from hardware.sim.render import RenderProcess, SceneState
from hardware.sim.scene import ARM_JOINTS, build_scene
from hardware.sim.tool import MOUNT_JOINTS, CompliantTool, tcp2flange_nominal
from hardware.transforms import FloatArray, invert, pos_quat_from_pose, pose_from_pos_quat, translation

SETTLE_S = 0.3


@dataclass(frozen=True)
class Truth:
    """Ground truth of the cell (tests and recordings only, never skills). Poses (4, 4), m.

    Attributes:
        time_s: simulated time, s.
        port2base: the port frame (socket opening centre, z into the socket).
        socket2base: the socket seat (port frame moved ``depth_m`` along its z).
        tag2base: the tag frame (corner A; moves with the cover).
        tag2port_closed: the tag frame in the port frame with the cover closed.
        cover_angle_deg: cover angle, deg (0 closed, > 0 swung open to the right).
        camera2flange: the true camera mount.
        tcp_true2base: true plug-tip pose (including mount deflection).
        mount_deflection: (x, y, z) m and (rx, ry) rad of the compliant mount, shape (5,).
        insertion_depth_m: plug tip beyond the housing face along the port axis, m (< 0: in
            front of the face).
        lateral_offset_m: plug tip distance from the socket axis, m.
        seated: tip within 1 mm of the seat and inside the hole.
        contact_force_base: total contact force of the port on the plug, (3,) N in base.
        contact_normal_force_n: sum of the normal forces between plug and port, N.
        cover_contact_n: sum of the normal forces between the tool and the cover, N.
    """

    time_s: float
    port2base: FloatArray
    socket2base: FloatArray
    tag2base: FloatArray
    tag2port_closed: FloatArray
    cover_angle_deg: float
    camera2flange: FloatArray
    tcp_true2base: FloatArray
    mount_deflection: FloatArray
    insertion_depth_m: float
    lateral_offset_m: float
    seated: bool
    contact_force_base: FloatArray
    contact_normal_force_n: float
    cover_contact_n: float


class ChargingCell:
    """The PyBullet charging cell.

    Args:
        config: scene settings (``robot.settings`` of a mission); default: the nominal cell.
        seed: seed of every random draw (scene randomization, F/T and image noise).
        limits: safety limits the robot enforces.

    Blocks ~1 s on construction (URDF loading and a 0.3 s settling run before ``t = 0``).
    """

    def __init__(self, config: CellConfig | None = None, seed: int = 0,
                 limits: SafetyLimits | None = None) -> None:
        self.config = config or CellConfig()
        self.seed = seed
        self.limits = limits or SafetyLimits()
        cfg = self.config
        self.scenario: Scenario = make_scenario(cfg, seed)
        self.intrinsics = cam.intrinsics_from_settings(cfg.camera)
        self.field = FieldEffects(cfg.field, seed, (cfg.camera.width_px, cfg.camera.height_px),
                                  self.intrinsics.camera_matrix)
        if cfg.field.any_on:
            self.scenario = self._field_scenario(self.scenario)
            self.intrinsics = CameraIntrinsics(self.intrinsics.width_px, self.intrinsics.height_px,
                                               self.intrinsics.camera_matrix, self.field.dist.copy())
        ft_rng, cam_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
        self._cam_rng = cam_rng
        self.scene = build_scene(cfg, self.scenario)
        sc = self.scene
        self.physics_dt_s = 1.0 / cfg.physics.rate_hz
        for j, q in zip(sc.arm_ids, cfg.robot.home_q_rad, strict=True):
            p.resetJointState(sc.robot, j, q, physicsClientId=sc.client)
        self.kinematics = Ur5Kinematics(tcp2flange_nominal(cfg))
        self.tool = CompliantTool(sc.client, sc.robot, sc.robot_joints, cfg,
                                  self.scenario.ft_bias, self.physics_dt_s)
        self.detent = CoverDetent(sc.client, sc.port, sc.hinge_id, self.scenario.detent_torque_nm,
                                  math.radians(cfg.cover.toggle_deg),
                                  math.radians(cfg.cover.open_deg))
        self.robot = SimRobot(
            sc.client, sc.robot, sc.arm_ids, self.tool, self.kinematics, self.limits,
            self.physics_dt_s, (self.scenario.ft_noise_force_std_n,
                                self.scenario.ft_noise_torque_std_nm), ft_rng,
            self.capture, self.intrinsics, (cfg.robot.position_gain, cfg.robot.velocity_gain))
        self._steps = 0
        self._closed = False
        self._occluder: int | None = None
        self._renderer: RenderProcess | None = None
        self._moving_joints = [j for j in range(p.getNumJoints(sc.robot, physicsClientId=sc.client))
                               if p.getJointInfo(sc.robot, j, physicsClientId=sc.client)[2] != p.JOINT_FIXED]
        self.faults = CellFaults({"occlude": self._occlude, "jam": self._jam, "flop": self._flop,
                                  "move_port": self._move_port, "slip": self._slip})
        """Fault switches (:mod:`hardware.sim.faults`); none scheduled by default."""
        if np.any(self.field.drift_n_per_s):
            self.robot.reading_filter = self._reading
        self.physics_ns = 0
        """Wall time spent in PyBullet's ``stepSimulation`` so far, ns."""
        # settle gravity sag of the mount and the joint motors, then restart the clock at 0
        n_settle = int(round(SETTLE_S * cfg.physics.rate_hz))
        for _ in range(n_settle // 8):
            self.robot.control_tick(8, self._physics_step)
        self.robot.time_s = 0.0
        self.robot.engine.time_s = 0.0

    @classmethod
    def from_settings(cls, settings: dict | None, seed: int = 0,
                      limits: SafetyLimits | None = None) -> ChargingCell:
        """Build from a mission's ``robot.settings`` mapping (validated by ``CellConfig``;
        raises pydantic's ValidationError with the offending locations)."""
        return cls(CellConfig.model_validate(settings or {}), seed, limits)

    # ------------------------------------------------------------------ stepping
    @property
    def time_s(self) -> float:
        """Simulated time since the start, s."""
        return self.robot.time_s

    @property
    def urdf_path(self) -> Path:
        """URDF of the robot with its tool as simulated (absolute mesh paths; the arm drawn
        with its collision meshes)."""
        return self.scene.robot_urdf_path

    @property
    def display_urdf_path(self) -> Path:
        """Same robot with the detailed DAE visuals (for a viewer such as Rerun)."""
        return self.scene.display_urdf_path

    @property
    def port_urdf_path(self) -> Path:
        """URDF of the port (housing, cover, tag)."""
        return self.scene.port_urdf_path

    def _physics_step(self) -> None:
        t0 = time.perf_counter_ns()
        p.stepSimulation(physicsClientId=self.scene.client)
        self.physics_ns += time.perf_counter_ns() - t0

    def step(self, dt_s: float) -> None:
        """Advance simulated time by one control period ``dt_s`` (a multiple of the physics
        period, e.g. 0.008 s = 8 steps at 1 kHz): run the controller and the physics
        substeps. Blocks ~1 ms per 8 substeps."""
        if self._closed:
            raise HardwareFault("the cell is closed; expected step() before close()")
        n = dt_s * self.config.physics.rate_hz
        n_int = int(round(n))
        if n_int < 1 or abs(n - n_int) > 1e-6 * max(1.0, n):
            raise HardwareError(
                f"expected dt_s to be a whole multiple of the physics period "
                f"{self.physics_dt_s:.6f} s (physics.rate_hz={self.config.physics.rate_hz:g}), "
                f"got {dt_s!r} s = {n:.3f} physics steps"
            )
        self.robot.control_tick(n_int, self._physics_step, self.detent.update)
        self._steps += n_int
        if self.faults.windows:
            self.robot.reading_filter = self._reading
            self.faults.update(self.time_s)

    def run_until_settled(self, timeout_s: float = 30.0, dt_s: float = 0.008) -> MotionStatus:
        """Step while the robot's motion is MOVING (at most ``timeout_s`` simulated seconds);
        return the final status. Blocking helper for tests and scripts."""
        for _ in range(int(round(timeout_s / dt_s))):
            if self.robot.engine.status is not MotionStatus.MOVING:
                break
            self.step(dt_s)
        return self.robot.engine.status

    def set_cover_angle_deg(self, angle_deg: float) -> None:
        """Teleport the cover to ``angle_deg`` (test setup, e.g. 105 = open)."""
        p.resetJointState(self.scene.port, self.scene.hinge_id, math.radians(angle_deg),
                          physicsClientId=self.scene.client)
        self.detent.update()

    def run(self, duration_s: float, dt_s: float = 0.008) -> None:
        """Step for ``duration_s`` with control period ``dt_s`` (blocking helper)."""
        for _ in range(int(round(duration_s / dt_s))):
            self.step(dt_s)

    def close(self) -> None:
        """Disconnect PyBullet and stop the render process. Idempotent."""
        if not self._closed:
            p.disconnect(self.scene.client)
            self._closed = True
            if self._renderer is not None:
                self._renderer.close()

    def __enter__(self) -> ChargingCell:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ camera
    def camera2base_true(self) -> FloatArray:
        """True pose of the camera optical frame in ``base`` (4, 4)."""
        sc = self.scene
        st = p.getLinkState(sc.robot, sc.robot_links["camera"], computeForwardKinematics=True,
                            physicsClientId=sc.client)
        return pose_from_pos_quat(st[4], st[5])

    def _reading(self, measured: FloatArray, time_s: float) -> FloatArray:
        """The F/T reading the robot reports: field drift, then any sensor fault."""
        out = self.field.wrench(measured, time_s)
        return self.faults.wrench(out, time_s) if self.faults.windows else out

    def _field_scenario(self, sc: Scenario) -> Scenario:
        """The scenario with the field's hand-eye error and port placement (module
        :mod:`hardware.sim.field`)."""
        from scipy.spatial.transform import Rotation

        f, fs, rz = self.field, self.config.field, self.config.randomization
        delta = np.eye(4)
        delta[:3, :3] = Rotation.from_rotvec(f.hand_eye_rotvec_rad).as_matrix()
        delta[:3, 3] = f.hand_eye_position_m
        port2base = sc.port2base
        if fs.value("port_position_m") > (rz.port_position_m if rz.enabled else 0.0):
            pt, o = self.config.port, f.port_offsets
            port2base = port2base_from(tuple(np.asarray(pt.position_m) + o[:3] * fs.value("port_position_m")),
                                       pt.yaw_deg + o[3] * fs.value("port_orientation_deg"),
                                       pt.tilt_deg + o[5] * fs.value("cover_tilt_deg"),
                                       pt.roll_deg + o[4] * fs.value("port_orientation_deg"))
        return dataclasses.replace(sc, camera2flange=sc.camera2flange @ delta, port2base=port2base)

    def _image_speed_pxps(self) -> tuple[float, float]:
        """Image motion at the centre from the camera's twist, (u, v) px/s (translation seen at
        the field's ``blur_depth_m``)."""
        state = self.robot.state()
        rot = self.camera2base_true()[:3, :3].T
        v = rot @ state.tcp_twist_base[:3]
        w = rot @ state.tcp_twist_base[3:]
        k = self.intrinsics.camera_matrix
        depth = self.config.field.blur_depth_m
        return (float(k[0, 0] * (v[0] / depth + w[1])), float(k[1, 1] * (v[1] / depth - w[0])))

    def render(self, noise: bool = True) -> np.ndarray:
        """Render the wrist camera now (RGB (H, W, 3) uint8); costs wall time only."""
        c = self.config.camera
        s = self.scenario
        img = cam.render_rgb(self.scene.client, self.intrinsics, self.camera2base_true(),
                             c.near_m, c.far_m, c.light_direction,
                             (s.light_ambient, s.light_diffuse, s.light_specular))
        if self.config.field.any_on:
            img = self.field.image(img, self._image_speed_pxps())
        return cam.add_noise(img, s.camera_noise_std_dn, self._cam_rng) if noise else img

    def capture(self) -> CameraFrame:
        """A camera frame at the current simulated time (``robot.capture()`` calls this):
        rendered here, or by the render process once :meth:`start_render_process` ran (then
        this waits for it)."""
        if self._renderer is not None:
            return self.request_frame().result(RENDER_TIMEOUT_S)
        return CameraFrame(self.faults.image(self.render(), self.time_s), self.intrinsics, self.time_s)

    def start_render_process(self) -> None:
        """Render the wrist camera in a separate process from now on (:mod:`hardware.sim.render`),
        so that ``robot.request_frame()`` never makes the caller wait: for runs paced by the wall
        clock. Returns at once (the process builds its world meanwhile). Idempotent."""
        if self._renderer is None and not self._closed:
            self._renderer = RenderProcess(self.config, self.scenario, self.seed)
            self.robot.request_frame_fn = self.request_frame

    def scene_state(self, noise: bool = True) -> SceneState:
        """What the camera can see now: every moving joint, the port, the cover, the occluder."""
        sc = self.scene
        states = p.getJointStates(sc.robot, self._moving_joints, physicsClientId=sc.client)
        port_pos, port_q = p.getBasePositionAndOrientation(sc.port, physicsClientId=sc.client)
        occluder = None
        if self._occluder is not None:
            pos, q = p.getBasePositionAndOrientation(self._occluder, physicsClientId=sc.client)
            occluder = (tuple(pos), tuple(q))
        speed = self._image_speed_pxps() if self.config.field.value("motion_blur_s") > 0 else (0.0, 0.0)
        return SceneState(tuple((j, float(st[0])) for j, st in zip(self._moving_joints, states, strict=True)),
                          (tuple(port_pos), tuple(port_q)), self.detent.angle_rad(), occluder, speed, noise)

    def request_frame(self) -> PendingFrame:
        """A frame exposed now (the scene's state taken at once, on the caller's thread), rendered
        by the render process if it runs (a blackout is decided now too), else rendered here."""
        if self._renderer is None:
            return ReadyFrame(self.capture())
        t = self.time_s
        black = self.faults.active("camera_blackout", t) is not None
        seq = self._renderer.request(self.scene_state())
        return _RenderedFrame(self._renderer, seq, black, self.intrinsics, t)

    # ------------------------------------------------------------------ fault actions
    def _occlude(self, on: bool) -> None:
        """Hang a grey card (visual only) 8 mm in front of the closed cover, over the tag."""
        sc, cfg = self.scene, self.config
        if on and self._occluder is None:
            w, h = cfg.tag.size_m
            shape = p.createVisualShape(p.GEOM_BOX, halfExtents=[w, h, 0.0005], rgbaColor=[0.5, 0.5, 0.5, 1],
                                        physicsClientId=sc.client)
            self._occluder = p.createMultiBody(0.0, -1, shape, physicsClientId=sc.client)
        if self._occluder is None:
            return
        cx, cy = cfg.tag.center_xy_m
        where = self.scenario.port2base @ translation(cx, cy, -0.0125) if on else translation(0.0, 0.0, -10.0)
        pos, q_xyzw = pos_quat_from_pose(where)
        p.resetBasePositionAndOrientation(self._occluder, pos, q_xyzw, physicsClientId=sc.client)

    def _jam(self, torque_nm: float | None) -> None:
        """Hold the cover hinge still with ``torque_nm`` (None: give it back to the detent)."""
        if torque_nm is None:
            self.detent.release()
            return
        self.detent.lock(torque_nm)

    def _flop(self, torque_nm: float | None) -> None:
        """Break the cover's open stop: a spring of ``torque_nm`` pulls it shut (None: mended)."""
        if torque_nm is None:
            self.detent.release()
            return
        self.detent.break_hinge(torque_nm)

    def _move_port(self, offset_m: FloatArray) -> None:
        """Move the port body by ``offset_m`` (3,) in base; the truth follows."""
        sc = self.scene
        moved = translation(*(float(v) for v in offset_m)) @ self.scenario.port2base
        pos, q_xyzw = pos_quat_from_pose(moved)
        p.resetBasePositionAndOrientation(sc.port, pos, q_xyzw, physicsClientId=sc.client)
        self.scenario = dataclasses.replace(self.scenario, port2base=moved)

    def _slip(self, offset_m: FloatArray | None) -> None:
        """Shift the plug in the gripper to ``offset_m`` (2,) in TCP x-y (None: back in place); the
        fault ramps it over its ``ramp_s`` so that the mount springs follow without a jolt."""
        rest = np.zeros(5)
        if offset_m is not None:
            rest[:2] = offset_m[:2]
        self.tool.rest_q = rest

    # ------------------------------------------------------------------ truth
    def _link_pose(self, body: int, link: int) -> FloatArray:
        st = p.getLinkState(body, link, computeForwardKinematics=True,
                            physicsClientId=self.scene.client)
        return pose_from_pos_quat(st[4], st[5])

    def cover_angle_deg(self) -> float:
        """Cover angle, deg (0 closed)."""
        return math.degrees(self.detent.angle_rad())

    def joint_positions(self) -> dict[str, float]:
        """Angles (rad) / positions (m) of every moving joint (arm, mount, cover hinge), by
        URDF joint name, for visualisation."""
        sc = self.scene
        names = [*ARM_JOINTS, *MOUNT_JOINTS]
        out = {n: float(p.getJointState(sc.robot, sc.robot_joints[n],
                                        physicsClientId=sc.client)[0]) for n in names}
        out["cover_hinge"] = self.detent.angle_rad()
        return out

    def truth(self) -> Truth:
        """Ground truth now (see :class:`Truth`)."""
        sc, cfg = self.scene, self.config
        port2base = self.scenario.port2base
        tip = self._link_pose(sc.robot, sc.robot_links["tcp"])
        tip_port = invert(port2base) @ tip
        depth = float(tip_port[2, 3])
        lateral = float(np.hypot(tip_port[0, 3], tip_port[1, 3]))
        plug_link = sc.robot_links["plug"]
        force = np.zeros(3)
        normal_sum = 0.0
        cover_n = 0.0
        for c in p.getContactPoints(sc.robot, sc.port, physicsClientId=sc.client):
            n_vec = np.asarray(c[7])  # contact normal on B (port) pointing toward A (robot)
            f = c[9] * n_vec + c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])
            if c[4] == sc.hinge_id or c[4] == sc.tag_link_id:
                cover_n += c[9]
            if c[3] == plug_link:
                force += f
                if c[4] == -1:
                    normal_sum += c[9]
        mount_q = np.array([p.getJointState(sc.robot, sc.robot_joints[n],
                                            physicsClientId=sc.client)[0] for n in MOUNT_JOINTS])
        seated = depth > cfg.socket.depth_m - 0.001 and lateral < 0.002
        return Truth(
            time_s=self.time_s, port2base=port2base.copy(),
            socket2base=port2base @ translation(z_m=cfg.socket.depth_m),
            tag2base=self._link_pose(sc.port, sc.tag_link_id),
            tag2port_closed=self.tag2port_closed(), cover_angle_deg=self.cover_angle_deg(),
            camera2flange=self.scenario.camera2flange.copy(), tcp_true2base=tip,
            mount_deflection=mount_q, insertion_depth_m=depth, lateral_offset_m=lateral,
            seated=seated, contact_force_base=force, contact_normal_force_n=normal_sum,
            cover_contact_n=cover_n)

    def tag2port_closed(self) -> FloatArray:
        """Tag frame in the port frame with the cover closed (constant), shape (4, 4)."""
        px, py = self.config.cover.pivot_xy_m
        return translation(px, py, 0.0) @ tag2cover_closed(self.config)


class _RenderedFrame:
    """A frame on its way from the render process (:class:`hardware.capabilities.PendingFrame`)."""

    def __init__(self, renderer: RenderProcess, seq: int, black: bool, intrinsics: CameraIntrinsics,
                 time_s: float) -> None:
        self._renderer, self._seq, self._black = renderer, seq, black
        self._intrinsics, self._time_s = intrinsics, time_s

    def done(self) -> bool:
        return self._renderer.ready(self._seq)

    def result(self, timeout_s: float | None = None) -> CameraFrame:
        image = self._renderer.result(self._seq, timeout_s)
        if self._black:  # the camera blackout fault, as decided at the exposure (CellFaults.image)
            image = np.zeros_like(image)
        return CameraFrame(image, self._intrinsics, self._time_s)
