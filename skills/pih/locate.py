"""``locate_part``: find the part with the fixed depth camera (the paper's point-cloud pipeline,
:mod:`perception.pointcloud`) and put the part's and the target hole's poses on the blackboard.

One depth frame at a time (rendering and the pipeline take ~0.2-1 s of wall time and no simulated
time; the arm is still): as fast as possible both inside one tick; on a wall-clock run the
pipeline runs on the perception worker (:func:`skills.common.perceive`) while later ticks poll
(the depth frame itself is still rendered in the tick). A frame whose part is not found is
retried up to ``max_frames``.
"""

from __future__ import annotations

import math
from concurrent.futures import Future
from functools import lru_cache
from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator

from executive import telemetry as tm
from executive.params import MissionFile, param
from executive.skill import RUNNING, Done, Skill, SkillContext, SkillParams, Status
from hardware.capabilities import DepthCamera
from perception.errors import PerceptionError
from perception.pointcloud import LocatorSettings, PartLocator, PartModel, PartNotFound
from skills.common import perceive, stop_if_moving
from skills.ev.common import PoseParam

FloatArray = np.ndarray


@lru_cache(maxsize=4)
def part_model(path: str, spacing_m: float) -> PartModel:
    """The part model sampled from an OBJ file (read once). ValueError naming the file:line."""
    try:
        return PartModel.from_obj(path, spacing_m)
    except PerceptionError as exc:
        raise ValueError(f"expected a part mesh (OBJ, metres), found '{path}': {exc}") from None


def _model_ok(path: str) -> str:
    part_model(path, 0.002)
    return path


ModelFile = Annotated[MissionFile, AfterValidator(_model_ok)]


class LocatePartParams(SkillParams):
    model: ModelFile = param(doc="the part's mesh (OBJ, metres, part frame; e.g. assets/cranfield_faceplate.obj)")
    hole2part: PoseParam = param(doc="the target hole's frame in the part frame (origin at the opening, z into "
                                     "the hole)")
    upright_axis: tuple[float, float, float] | None = param(
        (0.0, 0.0, 1.0), doc="the model axis pointing away from the table when the part rests on it (null: any)")
    voxel_m: float = param(0.005, unit="m", gt=0.001, le=0.05, doc="downsampling resolution (the paper: 5 mm)")
    cluster_tolerance_m: float = param(0.012, unit="m", gt=0.002, le=0.1, doc="Euclidean clustering distance")
    max_score_mm: float = param(4.0, unit="mm", gt=0, le=50, doc="largest accepted eq. (2) verification error")
    max_frames: int = param(3, ge=1, le=20, doc="depth frames to try before 'not_found'")
    settle_s: float = param(0.3, unit="s", ge=0, le=10, doc="wait for the arm to be still first")
    zero_ft: bool = param(True, doc="tare the F/T sensor while the tool is free and still")


def depth_colormap(depth_m: np.ndarray, near_m: float | None = None, far_m: float | None = None) -> np.ndarray:
    """A depth image as RGB (H, W, 3) uint8 for viewing: near blue-white, far dark; no depth black."""
    d = np.asarray(depth_m, dtype=np.float64)
    ok = np.isfinite(d)
    if not ok.any():
        return np.zeros((*d.shape, 3), np.uint8)
    lo = float(np.nanpercentile(d, 1)) if near_m is None else near_m
    hi = float(np.nanpercentile(d, 99)) if far_m is None else far_m
    u = np.clip((np.where(ok, d, hi) - lo) / max(hi - lo, 1e-6), 0.0, 1.0)
    rgb = np.stack([1.0 - u, 1.0 - 0.6 * u, 0.4 + 0.4 * (1 - u)], axis=-1)
    rgb[~ok] = 0.0
    return (rgb * 255).astype(np.uint8)


class LocatePart(Skill[LocatePartParams]):
    """Find the part with the depth camera (depth to points, 5 mm voxels, table removal,
    Euclidean clusters, PCA first guess, ICP on the part's mesh, normal-weighted verification)
    and write 'part2base' and 'hole2base' ('found'); 'not_found' with the step that failed."""

    name = "locate_part"
    Params = LocatePartParams
    outcomes = ("found", "not_found")
    failures = ("not_found",)
    writes = ("part2base", "hole2base")

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        """A box-shaped part written to a temp dir (the mock robot has no depth camera)."""
        import tempfile
        from pathlib import Path

        folder = Path(tempfile.mkdtemp(prefix="chargehand-contract-"))
        box = folder / "box.obj"
        box.write_text("v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nv 0 0 0.02\nv 0.1 0 0.02\nv 0.1 0.1 0.02\n"
                       "v 0 0.1 0.02\nf 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\n"
                       "f 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n")
        return {"model": str(box), "hole2part": {"translation_m": [0.05, 0.05, 0.02],
                                                 "rotvec_rad": [math.pi, 0.0, 0.0]},
                "max_frames": 1, "settle_s": 0.0}, {}

    def start(self, ctx: SkillContext) -> None:
        p = self.params
        stop_if_moving(ctx.robot)
        self._t0 = ctx.now_s()
        self._tried = 0
        self._zeroed = False
        self._last = ""
        settings = LocatorSettings(voxel_m=p.voxel_m, cluster_tolerance_m=p.cluster_tolerance_m,
                                   max_score_m=p.max_score_mm / 1000, upright_axis=p.upright_axis,
                                   inlier_m=p.voxel_m)
        self._pending: Future[Any] | None = None
        self._locator = PartLocator(part_model(p.model, min(0.002, p.voxel_m / 2)), settings)

    def tick(self, ctx: SkillContext) -> Status:
        p = self.params
        if ctx.now_s() - self._t0 < p.settle_s:
            return RUNNING
        camera = ctx.robot if isinstance(ctx.robot, DepthCamera) else None
        if camera is None:
            return Done("failed", f"the robot ({type(ctx.robot).__name__}) has no depth camera (capture_depth); "
                                  "locate_part needs one, e.g. the sim backend with layout: peg_in_hole")
        if p.zero_ft and not self._zeroed:
            ctx.robot.zero_ft()
            self._zeroed = True
        if self._pending is None:
            self._tried += 1
            frame = camera.capture_depth()
            ctx.publish(tm.Image("camera/image", depth_colormap(frame.depth_m), jpeg_quality=85))
            k = np.asarray(frame.intrinsics.camera_matrix, float)
            self._pending = perceive(ctx, self._locator.locate, frame.depth_m, k, frame.camera2base)
        if not self._pending.done():  # a wall-clock run: the fit runs on the perception worker
            return RUNNING
        pending, self._pending = self._pending, None
        try:
            est = pending.result(timeout=0)  # done: checked above
        except PartNotFound as exc:
            self._last = str(exc)
            ctx.log("warning", f"depth frame {self._tried}: {exc}")
            if self._tried >= p.max_frames:
                return Done("not_found", f"{self._tried} depth frame(s); last: {exc}")
            return RUNNING
        part2base = est.part2base
        hole2base = part2base @ p.hole2part.matrix()
        ctx.blackboard["part2base"] = part2base
        ctx.blackboard["hole2base"] = hole2base
        ctx.publish(tm.Points3D("world/pointcloud/scene", est.scene_points[::2], radii_m=0.0015,
                                color_rgb=(150, 150, 160)))
        ctx.publish(tm.Points3D("world/pointcloud/part", est.segment_points, radii_m=0.0012, color_rgb=(80, 200, 255)))
        ctx.publish(tm.Transform("world/estimated/faceplate", part2base, axis_length_m=0.06))
        ctx.publish(tm.Transform("world/estimated/hole", hole2base, axis_length_m=0.03))
        v = est.verification
        ctx.publish(tm.Scalars("plots/perception/part_fit", [v.score_m * 1000, v.model_inlier_fraction * 100,
                                                             v.scene_inlier_fraction * 100, est.icp_rms_m * 1000],
                               ("eq2 error mm", "model explained %", "segment explained %", "icp rms mm")))
        x, y, z = hole2base[:3, 3]
        yaw = math.degrees(math.atan2(part2base[1, 0], part2base[0, 0]))
        wall = max(est.timings_s.values(), default=0.0)  # the timings are cumulative
        return Done("found", f"part at ({part2base[0, 3]:.4f}, {part2base[1, 3]:.4f}) m, yaw {yaw:.2f} deg; hole at "
                             f"({x:.4f}, {y:.4f}, {z:.4f}) m; eq. (2) error {v.score_m * 1000:.2f} mm, "
                             f"{v.model_inlier_fraction:.0%} of the visible model explained; {wall:.2f} s")

    def stop(self, ctx: SkillContext) -> None:
        self._pending = None  # a fit still running on the perception worker is dropped
        stop_if_moving(ctx.robot)
