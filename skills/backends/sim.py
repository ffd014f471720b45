"""The ``sim`` backend: the PyBullet UR5 charging cell of ``hardware.sim``.

Settings are the cell's own (``hardware.sim.CellConfig``, the mission's
``robot.settings.sim``) plus how often to record. Ground truth (true port pose, cover angle,
insertion depth) goes to the recording and to the run summary, never to skills.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from pydantic import Field

from executive import telemetry as tm
from executive.backend import ContactModel
from executive.mission import LimitsSpec
from hardware.safety import release_contact
from hardware.sim import CellConfig, ChargingCell
from hardware.sim.tool import MOUNT_JOINTS
from hardware.transforms import invert, pose_error, pose_from_pos_quat
from skills.backends.common import MAKE_SAFE_DT_S, RobotTelemetry, robot_model_records, safety_limits


class SimSettings(CellConfig):
    """``robot.settings.sim``: the charging cell (see docs/hardware.md) and recording rates."""

    telemetry_every: int = Field(5, ge=1, le=1000, description="ticks between pose records")


class SimBackend:
    """Backend protocol over :class:`hardware.sim.ChargingCell`. ``step`` blocks for the
    physics (about 1 ms per 8 substeps at 1 kHz)."""

    realtime = False

    def __init__(self, settings: SimSettings, limits: LimitsSpec, seed: int) -> None:
        self.limits = safety_limits(limits)
        self.settings = settings
        config = CellConfig.model_validate(settings.model_dump(exclude={"telemetry_every"}))
        self.cell = ChargingCell(config, seed=seed, limits=self.limits)
        self.robot = self.cell.robot
        self._telemetry = RobotTelemetry(settings.telemetry_every)
        self._every = settings.telemetry_every
        self._peak_force_n = 0.0
        self._peak_lateral_n = 0.0
        self._max_depth_m = -1.0
        self._closed = False
        self._pending: list[tm.Record] = []
        self._mount = set(MOUNT_JOINTS)
        self.estimate_errors: dict[str, tuple[float, float]] = {}
        self.last_physics_ns = 0
        """Wall time the last ``step`` spent in PyBullet's physics steps, ns (the runner's cycle
        accounting reports it apart from the controller's work)."""

    def observe(self, record: tm.Record) -> None:
        """Compare the skills' pose estimates with the ground truth (errors go to the recording
        and the summary; skills never see them)."""
        if not isinstance(record, tm.Transform) or not record.path.startswith("world/estimated/"):
            return
        what = record.path.rsplit("/", 1)[-1]
        truth = self.cell.truth()
        true_pose = {"port": truth.port2base, "tag": truth.tag2base}.get(what)
        if true_pose is None:
            return
        error_m, error_rad = pose_error(np.asarray(record.matrix), true_pose)
        position_mm, angle_deg = error_m * 1000, float(np.degrees(error_rad))
        self.estimate_errors[what] = (position_mm, angle_deg)
        self._pending.append(tm.Scalars(f"plots/perception/{what}_error", [position_mm, angle_deg],
                                        ("position mm", "rotation deg")))
    def begin_run(self, paced: bool) -> None:
        """On a run paced by the wall clock the wrist camera renders in its own process
        (:mod:`hardware.sim.render`); as fast as possible it renders in-process (deterministic)."""
        if paced:
            self.cell.start_render_process()

    def step(self, dt_s: float) -> None:
        self._every = self._telemetry.set_period(dt_s)
        # the whole simulated robot (physics and the simulated UR controller: trajectory
        # sampling, servo IK, guards at 1 kHz), which on a real arm runs on its controller
        before = time.perf_counter_ns()
        self.cell.step(dt_s)
        self.last_physics_ns = time.perf_counter_ns() - before

    def fault(self) -> str | None:
        return self.robot.state().fault or self.cell.faults.sensor_fault(self.cell.time_s)

    def safe_stop(self) -> None:
        if not self._closed:
            self.robot.stop()

    def make_safe(self, timeout_s: float) -> tuple[bool, str]:
        """Unlock a protective stop and back off a contact (blocks; steps the cell)."""
        if self._closed:
            return True, ""
        return release_contact(self.robot, self.cell.step, dt_s=MAKE_SAFE_DT_S, timeout_s=timeout_s)

    def telemetry(self, tick: int) -> Sequence[tm.Record]:
        state = self.robot.state()
        w = state.wrench_tcp
        self._peak_force_n = max(self._peak_force_n, float(np.linalg.norm(w[:3])))
        self._peak_lateral_n = max(self._peak_lateral_n, float(np.hypot(w[0], w[1])))
        out = list(self._telemetry.records(tick, state))
        if self._pending:
            out += self._pending
            self._pending = []
        if tick % self._every == 0:
            truth = self.cell.truth()
            self._max_depth_m = max(self._max_depth_m, truth.insertion_depth_m)
            joints = self.cell.joint_positions()
            cover = joints.pop("cover_hinge")
            out.append(tm.JointAngles("world/robot", {k: v for k, v in joints.items() if k in self._mount}))
            out.append(tm.JointAngles("world/port", {"cover_hinge": cover}))
            out.append(tm.Scalars("plots/truth/cover_angle_deg", [truth.cover_angle_deg], ("true cover angle deg",)))
            out.append(tm.Scalars("plots/truth/insertion_mm", [truth.insertion_depth_m * 1000,
                                                               truth.lateral_offset_m * 1000],
                                  ("true depth mm", "true lateral offset mm")))
            out.append(tm.Transform("world/truth/plug_tip", truth.tcp_true2base, axis_length_m=0.02))
            # the plug tip's error to the socket axis (port z), as a segment in the 3D close-up
            tip_port = invert(truth.port2base) @ truth.tcp_true2base[:, 3]
            on_axis = truth.port2base @ np.array([0.0, 0.0, tip_port[2], 1.0])
            out.append(tm.LineStrip3D("world/truth/tip_to_axis",
                                      np.array([truth.tcp_true2base[:3, 3], on_axis[:3]]), color_rgb=(230, 40, 40)))
        return out

    def static_telemetry(self) -> Sequence[tm.Record]:
        truth = self.cell.truth()
        records = [r for r in robot_model_records(self.limits) if not isinstance(r, tm.RobotModel)]
        return [
            tm.RobotModel("world/robot", str(self.cell.display_urdf_path), root2parent=self._body_pose("robot")),
            tm.RobotModel("world/port", str(self.cell.port_urdf_path), root2parent=self._body_pose("port")),
            *records,
            tm.Transform("world/truth/port", truth.port2base, axis_length_m=0.05),
            tm.Transform("world/truth/tag", truth.tag2base, axis_length_m=0.02),
            tm.Transform("world/truth/camera2flange", truth.camera2flange),
            tm.LineStrip3D("world/truth/socket_axis",
                           np.array([(truth.port2base @ np.array([0.0, 0.0, z, 1.0]))[:3] for z in (-0.15, 0.03)]),
                           color_rgb=(40, 200, 90)),
        ]

    def _body_pose(self, which: str) -> np.ndarray:
        """Pose of a PyBullet body's root link in base (the cell's world), (4, 4)."""
        import pybullet as p

        scene = self.cell.scene
        body = scene.robot if which == "robot" else scene.port
        pos, q_xyzw = p.getBasePositionAndOrientation(body, physicsClientId=scene.client)
        return pose_from_pos_quat(pos, q_xyzw)

    def summary(self) -> dict[str, Any]:
        truth = self.cell.truth()
        port_t = truth.port2base[:3, 3]
        tcp_in_port = invert(truth.port2base) @ truth.tcp_true2base
        return {
            "seed": self.cell.seed,
            "cover_angle_deg": round(truth.cover_angle_deg, 1),
            "max_insertion_depth_mm": round(self._max_depth_m * 1000, 2),
            "socket_depth_mm": round(self.cell.config.socket.depth_m * 1000, 2),
            "final_tip_depth_mm": round(float(tcp_in_port[2, 3]) * 1000, 2),
            "peak_force_n": round(self._peak_force_n, 2),
            "peak_lateral_force_n": round(self._peak_lateral_n, 2),
            "peak_true_force_n": round(self.robot.peak_force_n, 2),
            "true_port_m": [round(float(v), 4) for v in port_t],
            **{f"{k}_estimate_error_mm": round(v[0], 3) for k, v in self.estimate_errors.items()},
            **{f"{k}_estimate_error_deg": round(v[1], 3) for k, v in self.estimate_errors.items()},
            **({"faults": "; ".join(self.cell.faults.events)} if self.cell.faults.windows else {}),
        }

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.cell.close()


class SimBackendFactory:
    """Entry point ``sim``."""

    name = "sim"
    settings_model = SimSettings

    def create(self, settings: SimSettings | None, limits: LimitsSpec, seed: int) -> Any:
        settings = settings or SimSettings.model_validate({})
        if settings.layout == "peg_in_hole":  # the peg-in-hole table (docs/peg_in_hole.md)
            from skills.backends.sim_pih import PihSimBackend

            return PihSimBackend(settings, limits, seed)
        return SimBackend(settings, limits, seed)

    @staticmethod
    def contact_model(settings: SimSettings) -> ContactModel:
        """The plug mount's stiffest spring (the environment is far stiffer, so the mount sets
        the series stiffness), checked at every physics step."""
        if settings.layout == "peg_in_hole":  # the gripper's springs hold the peg
            g = settings.peg_in_hole.gripper
            return ContactModel(max(g.axial_stiffness_npm, g.lateral_stiffness_npm), 1.0 / settings.physics.rate_hz)
        mount = settings.mount
        return ContactModel(max(mount.axial_stiffness_npm, mount.lateral_stiffness_npm), 1.0 / settings.physics.rate_hz)

    @staticmethod
    def check_rate(settings: SimSettings, rate_hz: float) -> str | None:
        """The control period must be a whole number of physics steps."""
        steps = settings.physics.rate_hz / rate_hz
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            ok = [r for r in (125, 200, 250, 500) if (settings.physics.rate_hz / r).is_integer()]
            return (f"expected a rate that divides the physics rate ({settings.physics.rate_hz:g} Hz) into whole "
                    f"steps, e.g. {', '.join(map(str, ok))} Hz; found {rate_hz:g} Hz ({steps:.3f} steps)")
        return None
