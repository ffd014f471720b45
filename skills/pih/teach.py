"""Teaching in simulation: build the peg-in-hole table for a seed, find the faceplate with the
depth camera (as the missions do), and record the scripted demonstrator's insertion against the
estimated hole frame (blocking; about 15-25 s of simulated time, a few seconds of wall time).

The recording starts with the peg still at the start of the strategy (the paper's 'initial
position of the recorded trajectory') and ends after the peg rests on the bottom.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hardware.interface import MotionStatus, SafetyLimits
from hardware.sim.config import CellConfig
from hardware.sim.pih.cell import PegInHoleCell
from hardware.sim.pih.faceplate import faceplate_mesh, hole2faceplate
from hardware.transforms import invert, pose_error
from perception.pointcloud import PartLocator, PartModel
from skills.pih.demo_file import Demonstration
from skills.pih.demonstrator import PegGeometry, ScriptedDemonstrator, tip2tcp_from_grasp
from skills.pih.recorder import DemoRecorder, RecordingError
from skills.pih.servo import PoseServo

CONTROL_RATE_HZ = 125.0
TEACH_LIMITS = SafetyLimits(max_force_n=80.0, max_torque_nm=8.0, max_tcp_speed_mps=0.25,
                            workspace_min_m=(-0.9, -0.9, 0.0), workspace_max_m=(0.9, 0.9, 0.9))


@dataclass
class TeachReport:
    """How a simulated teaching run went (figures for the command's output and benchmarks)."""

    demonstration: Demonstration
    steps: list[str]
    hole_estimate_error_mm: float
    hole_estimate_error_deg: float
    grasp_error_mm: float
    grasp_error_deg: float
    final_depth_mm: float
    seated: bool
    peak_force_n: float
    sim_time_s: float
    wall_time_s: float
    extra: dict[str, Any] = field(default_factory=dict)


def default_hole(peg: str) -> str:
    """The faceplate hole a peg goes into by default."""
    return "round" if peg == "round" else "square_1"


def teach_config(settings: dict[str, Any] | None, peg: str) -> CellConfig:
    """The cell config of a teaching run: ``settings`` (a mission's ``robot.settings.sim``, may be
    empty) with the peg-in-hole layout, the given peg and randomization on."""
    raw = dict(settings or {})
    raw.pop("telemetry_every", None)
    raw["layout"] = "peg_in_hole"
    pih = dict(raw.get("peg_in_hole") or {})
    pih["peg"] = {**dict(pih.get("peg") or {}), "shape": peg}
    pih.setdefault("randomization", {"enabled": True})
    raw["peg_in_hole"] = pih
    return CellConfig.model_validate(raw)


def teach_in_sim(peg: str, seed: int, settings: dict[str, Any] | None = None, hole: str | None = None,
                 task: str | None = None, command: str = "", timeout_s: float = 90.0) -> TeachReport:
    """Record one scripted demonstration in the simulated table. Raises RecordingError when the
    demonstration fails (it did not reach the bottom) and the perception or hardware errors."""
    wall0 = time.perf_counter()
    cfg = teach_config(settings, peg)
    pih = cfg.peg_in_hole
    hole = hole or default_hole(peg)
    if hole not in pih.faceplate.holes:
        raise RecordingError(f"hole '{hole}': the faceplate has {', '.join(pih.faceplate.holes)}")
    dt = 1.0 / CONTROL_RATE_HZ
    with PegInHoleCell(cfg, seed=seed, limits=TEACH_LIMITS) as cell:
        robot = cell.robot
        vertices, faces = faceplate_mesh(pih.faceplate)
        locator = PartLocator(PartModel.from_mesh("faceplate", vertices, faces), locator_settings())
        frame = robot.capture_depth()
        estimate = locator.locate(frame.depth_m, frame.intrinsics.camera_matrix, frame.camera2base)
        hole2base_est = estimate.part2base @ hole2faceplate(pih.faceplate, hole)
        hole2base_true = cell.holes2base()[hole]
        err_m, err_rad = pose_error(hole2base_est, hole2base_true)
        spec = pih.faceplate.holes[hole]
        geometry = PegGeometry(peg, pih.peg.width_m, spec.size_m, spec.chamfer_m, pih.faceplate.thickness_m)
        tip2tcp = tip2tcp_from_grasp(cell.scenario.grasp2mount, pih.peg.length_m)
        demo = ScriptedDemonstrator(geometry, hole2base_true, tip2tcp, np.random.default_rng([seed, 7]))
        robot.zero_ft()
        above = demo.tcp_target(demo.start_pose)
        robot.move_linear(above @ _lift(0.04), 0.15, 0.5)
        cell.run_until_settled(20.0, dt)
        robot.move_linear(above, 0.03, 0.3)
        if cell.run_until_settled(20.0, dt) is not MotionStatus.DONE:
            raise RecordingError(f"could not reach the start of the demonstration: {robot.state().stop_reason}")
        cell.run(0.3, dt)
        recorder = DemoRecorder(hole2base_est)
        servo = PoseServo()
        peak = 0.0
        t0 = cell.time_s
        while not demo.done:
            state = robot.state()
            if state.motion is MotionStatus.PROTECTIVE_STOP:
                raise RecordingError(f"protective stop during the demonstration: {state.stop_reason}")
            recorder.sample(state)
            peak = max(peak, float(np.linalg.norm(state.wrench_tcp[:3])))
            servo.command(robot, demo.tick(dt, state.wrench_tcp))
            cell.step(dt)
            if cell.time_s - t0 > timeout_s:
                raise RecordingError(f"the demonstration took longer than {timeout_s:g} s (stuck in {demo.steps[-1]})")
        robot.stop()
        cell.run(0.1, dt)
        truth = cell.truth()
        if truth.insertion_depth_m < pih.faceplate.thickness_m - 0.003:
            raise RecordingError(f"the scripted demonstration did not reach the bottom: depth "
                                 f"{truth.insertion_depth_m * 1000:.1f} mm of {pih.faceplate.thickness_m * 1000:.0f}")
        grasp_mm, grasp_deg = cell.scenario.grasp_error_mm_deg
        source = (f"simulated scripted demonstrator, seed {seed}, {peg} peg, hole '{hole}' located by the depth camera "
                  f"({err_m * 1000:.2f} mm, {np.degrees(err_rad):.2f} deg from the truth)")
        result = recorder.demonstration(task or f"peg_in_hole_{peg}", peg, hole, CONTROL_RATE_HZ, source, command)
        return TeachReport(result, demo.steps, err_m * 1000, float(np.degrees(err_rad)), grasp_mm, grasp_deg,
                           truth.insertion_depth_m * 1000, truth.seated, peak, cell.time_s,
                           time.perf_counter() - wall0)


def _lift(dz_m: float) -> np.ndarray:
    """A pose offset of ``dz_m`` back along the TCP axis."""
    out = np.eye(4)
    out[2, 3] = -dz_m
    return out


def locator_settings() -> Any:
    """The locator settings the peg-in-hole skills use for the faceplate (upright on the table)."""
    from perception.pointcloud import LocatorSettings

    return LocatorSettings(upright_axis=(0.0, 0.0, 1.0))


__all__ = ["TeachReport", "default_hole", "invert", "teach_config", "teach_in_sim"]
