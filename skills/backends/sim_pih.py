"""The ``sim`` backend with ``layout: peg_in_hole``: the peg-in-hole table of
:mod:`hardware.sim.pih`. Ground truth (faceplate and hole poses, the true peg tip, insertion
depth, tilt) goes to the recording and to the run summary, never to skills.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from executive import telemetry as tm
from executive.mission import LimitsSpec
from hardware.safety import release_contact
from hardware.sim.config import CellConfig
from hardware.sim.pih.cell import PegInHoleCell
from hardware.sim.tool import MOUNT_JOINTS
from hardware.transforms import invert, pose_from_pos_quat
from skills.backends.common import MAKE_SAFE_DT_S, RobotTelemetry, robot_model_records, safety_limits

if TYPE_CHECKING:
    from skills.backends.sim import SimSettings


def _pose_error(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    error = invert(truth) @ np.asarray(estimate)
    angle = float(np.degrees(np.arccos(np.clip((np.trace(error[:3, :3]) - 1) / 2, -1.0, 1.0))))
    return float(np.linalg.norm(error[:3, 3])) * 1000, angle


class PihSimBackend:
    """Backend protocol over :class:`hardware.sim.pih.cell.PegInHoleCell`. ``step`` blocks for
    the physics (1-3 ms per 8 substeps at 1 kHz)."""

    realtime = False

    def __init__(self, settings: SimSettings, limits: LimitsSpec, seed: int) -> None:
        self.limits = safety_limits(limits)
        self.settings = settings
        config = CellConfig.model_validate(settings.model_dump(exclude={"telemetry_every"}))
        self.cell = PegInHoleCell(config, seed=seed, limits=self.limits)
        self.robot = self.cell.robot
        self._telemetry = RobotTelemetry(settings.telemetry_every)
        self._every = settings.telemetry_every
        self._peak_force_n = 0.0
        self._peak_lateral_n = 0.0
        self._max_depth_m = -1.0
        self._closed = False
        self._pending: list[tm.Record] = []
        self.last_physics_ns = 0
        self._mount = set(MOUNT_JOINTS)
        self.estimate_errors: dict[str, tuple[float, float]] = {}

    def observe(self, record: tm.Record) -> None:
        """Compare the skills' faceplate and hole estimates with the truth (to the recording and
        the summary; skills never see them)."""
        if not isinstance(record, tm.Transform) or not record.path.startswith("world/estimated/"):
            return
        what = record.path.rsplit("/", 1)[-1]
        truth = self.cell.truth()
        if what == "faceplate":
            true_pose = truth.faceplate2base
        elif what == "hole":
            holes = truth.holes2base
            true_pose = min(holes.values(), key=lambda h: float(np.linalg.norm(h[:3, 3] - record.matrix[:3, 3])))
        else:
            return
        self.estimate_errors[what] = _pose_error(record.matrix, true_pose)
        mm, deg = self.estimate_errors[what]
        self._pending.append(tm.Scalars(f"plots/perception/{what}_error", [mm, deg], ("position mm", "rotation deg")))

    def step(self, dt_s: float) -> None:
        self._every = self._telemetry.set_period(dt_s)
        before = time.perf_counter_ns()  # the simulated robot, as in the EV cell's backend
        self.cell.step(dt_s)
        self.last_physics_ns = time.perf_counter_ns() - before

    def fault(self) -> str | None:
        return self.robot.state().fault

    def safe_stop(self) -> None:
        if not self._closed:
            self.robot.stop()

    def make_safe(self, timeout_s: float) -> tuple[bool, str]:
        """Unlock a protective stop and back off a contact (blocks; steps the table)."""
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
            out.append(tm.JointAngles("world/robot", {k: v for k, v in joints.items() if k in self._mount}))
            out.append(tm.Scalars("plots/truth/insertion_mm", [truth.insertion_depth_m * 1000,
                                                               truth.lateral_offset_m * 1000, truth.tilt_deg],
                                  ("depth", "lateral offset", "tilt deg")))
            out.append(tm.Transform("world/truth/peg_tip", truth.tcp_true2base, axis_length_m=0.02))
        return out

    def static_telemetry(self) -> Sequence[tm.Record]:
        truth = self.cell.truth()
        records = [r for r in robot_model_records(self.limits) if not isinstance(r, tm.RobotModel)]
        sc = self.cell.scene
        out: list[tm.Record] = [
            tm.RobotModel("world/robot", str(self.cell.display_urdf_path), root2parent=self._body_pose(sc.robot)),
            tm.RobotModel("world/faceplate", str(sc.faceplate_urdf_path), root2parent=self._body_pose(sc.faceplate)),
            tm.RobotModel("world/table", str(sc.table_urdf_path), root2parent=self._body_pose(sc.table)),
            *records,
            tm.Transform("world/truth/faceplate", truth.faceplate2base, axis_length_m=0.06),
            tm.Transform("world/depth_camera", self.cell.camera2base_true, axis_length_m=0.05),
        ]
        out += [tm.Transform(f"world/truth/holes/{name}", pose, axis_length_m=0.03)
                for name, pose in truth.holes2base.items()]
        return out

    def _body_pose(self, body: int) -> np.ndarray:
        import pybullet as p

        pos, q_xyzw = p.getBasePositionAndOrientation(body, physicsClientId=self.cell.scene.client)
        return pose_from_pos_quat(pos, q_xyzw)

    def summary(self) -> dict[str, Any]:
        truth = self.cell.truth()
        scen = self.cell.scenario
        grasp_mm, grasp_deg = scen.grasp_error_mm_deg
        fp = truth.faceplate2base
        return {
            "seed": self.cell.seed,
            "layout": "peg_in_hole",
            "hole": truth.hole,
            "max_insertion_depth_mm": round(self._max_depth_m * 1000, 2),
            "hole_depth_mm": round(self.cell.config.peg_in_hole.faceplate.thickness_m * 1000, 2),
            "final_depth_mm": round(truth.insertion_depth_m * 1000, 2),
            "peak_force_n": round(self._peak_force_n, 2),
            "peak_lateral_force_n": round(self._peak_lateral_n, 2),
            "grasp_error_mm": round(grasp_mm, 3),
            "grasp_error_deg": round(grasp_deg, 3),
            "true_faceplate_m": [round(float(v), 4) for v in fp[:3, 3]],
            "true_faceplate_yaw_deg": round(float(np.degrees(np.arctan2(fp[1, 0], fp[0, 0]))), 2),
            **{f"{k}_estimate_error_mm": round(v[0], 3) for k, v in self.estimate_errors.items()},
            **{f"{k}_estimate_error_deg": round(v[1], 3) for k, v in self.estimate_errors.items()},
        }

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.cell.close()
