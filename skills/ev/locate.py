"""``locate_port``: find the tag on the cover, average several frames, and put the port, tag
and cover tilt on the blackboard.

Per frame: capture, detect the tag (features + homography + EPnP and refinement, or ArUco),
``tag2base = flange2base @ camera2flange @ tag2camera``, ``port2base = tag2base @ inv(tag2port)``.
One frame at a time: as fast as possible, captured and detected inside one tick (the render and
the detection cost 100-250 ms of wall time in simulation, none of simulated time); on a
wall-clock run the frame is requested from the tick and rendered (or exposed) elsewhere, and its
detection runs on the perception worker (:func:`skills.common.perceive`) while later ticks poll.
"""

from __future__ import annotations

import math
from concurrent.futures import Future
from typing import Any

import cv2
import numpy as np
from pydantic import model_validator

from executive import telemetry as tm
from executive.params import param
from executive.skill import RUNNING, Done, Skill, SkillContext, SkillParams, Status
from hardware.capabilities import FrameRequests, PendingFrame
from hardware.interface import CameraFrame
from hardware.transforms import invert
from perception.errors import NotFoundReason, PerceptionError, TagNotFound
from skills.common import perceive, stop_if_moving
from skills.ev.common import (
    FloatArray,
    TagParams,
    average_poses,
    camera2flange_from,
    flange2base,
    frame_image,
    perception_camera,
    tag_detector,
    validate_tag_params,
)


class LocateParams(SkillParams):
    tag: TagParams = param(doc="tag detector, hand-eye file and tag-to-port offset")
    frames: int = param(3, ge=1, le=30, doc="detections to average")
    max_frames: int = param(8, ge=1, le=100, doc="frames to try before giving up")
    settle_s: float = param(0.2, unit="s", ge=0, le=10, doc="wait for the arm to be still before the first frame")
    zero_ft: bool = param(True, doc="tare the F/T sensor while the tool is free and still")
    max_spread_mm: float = param(2.0, unit="mm", gt=0, le=50, doc="frames farther apart than this are 'unstable'")

    @model_validator(mode="after")
    def _check(self) -> LocateParams:
        validate_tag_params(self.tag)
        if self.max_frames < self.frames:
            raise ValueError(f"max_frames: expected at least frames={self.frames}, found {self.max_frames}")
        return self


def cover_tilt_deg(tag2base: FloatArray) -> float:
    """Angle of the cover's outward normal (-z of the tag) above the horizontal plane of
    ``base``, degrees; positive when the cover looks upward."""
    normal = -np.asarray(tag2base)[:3, 2]
    return math.degrees(math.asin(float(np.clip(normal[2], -1.0, 1.0))))


def outline_px(tag2camera: FloatArray, camera_matrix: FloatArray, dist: FloatArray, size_mm: tuple[float, float]
               ) -> FloatArray:
    """The tag outline A-B-C-D-A reprojected with the estimated pose, (5, 2) px."""
    w, h = size_mm[0] / 1000, size_mm[1] / 1000
    corners = np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0], [0, 0, 0]], float)
    rvec, _ = cv2.Rodrigues(tag2camera[:3, :3])
    pts, _ = cv2.projectPoints(corners, rvec, tag2camera[:3, 3], camera_matrix, dist)
    return np.asarray(pts, dtype=np.float64).reshape(-1, 2)


FRAME_TIMEOUT_S = 60.0
"""Longest wait for a requested camera frame (the first one starts the sim's render process), s."""
_MISMATCH = (NotFoundReason.TOO_FEW_MATCHES, NotFoundReason.TOO_FEW_INLIERS)
"""Detector failures of a frame that has features, but not the template's."""


class LocatePort(Skill[LocateParams]):
    """Find the tag on the port cover in several camera frames and estimate the port pose, the
    tag pose and the cover tilt ('found'); 'not_found' with the detector's reason otherwise."""

    name = "locate_port"
    Params = LocateParams
    outcomes = ("found", "not_found")
    failures = ("not_found",)
    writes = ("port2base", "tag2base", "cover_tilt_deg")

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        """The simulated tag's template and the nominal camera mount, written to a temp dir."""
        import tempfile
        from pathlib import Path

        from hardware.sim import CellConfig, tag_template_image
        from hardware.transforms import pose_from_pos_rpy
        from perception.calibration.files import save_hand_eye
        from perception.calibration.handeye import BoardSpread, HandEyeResult

        folder = Path(tempfile.mkdtemp(prefix="chargehand-contract-"))
        cfg = CellConfig()
        template = folder / "tag.png"
        cv2.imwrite(str(template), np.asarray(tag_template_image(seed=cfg.tag.texture_seed))[:, :, ::-1])
        mount = cfg.camera.camera2flange
        camera2flange = pose_from_pos_rpy(mount.xyz_m, np.radians(mount.rpy_deg))
        save_hand_eye(folder / "mount.yaml", HandEyeResult("tsai", camera2flange,
                                                           BoardSpread(np.eye(4), 0.0, 0.0, 0.0, 0.0)))
        return {"tag": {"template": str(template), "camera2flange": str(folder / "mount.yaml"),
                        "tag2port": {"translation_m": [-0.017, -0.012, -0.0047]}},
                "max_frames": 2, "frames": 1, "settle_s": 0.0}, {}

    def start(self, ctx: SkillContext) -> None:
        stop_if_moving(ctx.robot)
        self._t0 = ctx.now_s()
        self._zeroed = False
        self._tried = 0
        self._tag2base: list[FloatArray] = []
        self._last_reason = ""
        self._inconsistent = 0  # frames with features of which too few match the template
        self._prior: FloatArray | None = None
        self._pending: Future[tuple[Any, Any, Any, PerceptionError | None]] | None = None
        self._pending_state: Any = None
        self._camera2flange = camera2flange_from(self.params.tag.camera2flange)
        self._tag2port = self.params.tag.tag2port.matrix()

    def tick(self, ctx: SkillContext) -> Status:
        p = self.params
        if self._pending is None:
            if ctx.now_s() - self._t0 < p.settle_s:
                return RUNNING
            if p.zero_ft and not self._zeroed:
                ctx.robot.zero_ft()
                self._zeroed = True
            self._tried += 1
            self._request(ctx)
        assert self._pending is not None
        if not self._pending.done():  # a wall-clock run: the frame or its detection is still on its way
            return RUNNING
        self._take(ctx)
        if len(self._tag2base) >= p.frames:
            return self._finish(ctx)
        if self._tried >= p.max_frames:
            return Done("not_found", self._mismatch() + f"{len(self._tag2base)} of {p.frames} detections in "
                                     f"{self._tried} frames; last: {self._last_reason}")
        return RUNNING

    def stop(self, ctx: SkillContext) -> None:
        """Perception has ended: clear the camera panel (frame, corners, outline), so that the
        viewer never shows this frame as the current one while the arm moves on. A detection
        still on its way is dropped."""
        self._pending = None
        ctx.publish(tm.Clear("camera/image"))

    def _request(self, ctx: SkillContext) -> None:
        """Expose a frame now (with the robot state it is seen from) and start its detection
        (:func:`skills.common.perceive`: done at once as fast as possible, on the perception
        worker on a wall-clock run)."""
        robot = ctx.robot
        pending = robot.request_frame() if isinstance(robot, FrameRequests) else None
        self._pending_state = robot.state()
        self._pending = perceive(ctx, _detect, pending, robot, self.params.tag, self._prior)

    def _take(self, ctx: SkillContext) -> None:
        """Use the finished detection: publish the frame, and the tag pose in base."""
        assert self._pending is not None
        frame, camera, det, error = self._pending.result(timeout=0)  # done: the tick checked
        self._pending = None
        p = self.params
        ctx.publish(tm.Image("camera/image", frame.image_rgb))
        if det is None:
            self._last_reason = str(error)
            if isinstance(error, TagNotFound) and error.reason in _MISMATCH:
                self._inconsistent += 1
            ctx.log("warning", f"frame {self._tried}: {error}")
            ctx.publish(tm.Text("camera/detections", str(error), level="WARN"))
            return
        self._prior = det.tag2camera
        tag2base = flange2base(self._pending_state, ctx.robot.tcp2flange) @ self._camera2flange @ det.tag2camera
        self._tag2base.append(tag2base)
        ctx.publish(tm.Points2D("camera/image/corners", det.corners_px, ("A", "B", "C", "D"), (255, 60, 60)))
        ctx.publish(tm.LineStrips2D("camera/image/reprojected", [outline_px(
            det.tag2camera, camera.camera_matrix_px, camera.dist_coeffs, p.tag.tag_size_mm)], (60, 255, 60)))
        ctx.publish(tm.Scalars("plots/perception/detection", [det.reprojection_error_px], ("reprojection error px",)))
        ctx.publish(tm.Scalars("plots/perception/inliers", [float(det.inlier_count)], ("inliers",)))
        ctx.publish(tm.Scalars("plots/perception/distance_mm", [det.distance_m * 1000], ("tag distance mm",)))

    def _mismatch(self) -> str:
        """``template mismatch: ...`` when no frame was found and every one had features of
        which too few match the template (another tag on the cover, or the tag hidden behind
        something textured), else ``""`` (a dark frame or no tag in view has too few features)."""
        if self._tag2base or self._inconsistent < self._tried:
            return ""
        from pathlib import Path

        name = Path(self.params.tag.template or "").name
        return (f"template mismatch: every frame has features, but too few match template '{name}' (the tag "
                f"on the cover is not this template, or it is hidden): ")

    def _finish(self, ctx: SkillContext) -> Done:
        p = self.params
        positions = np.array([t[:3, 3] for t in self._tag2base])
        spread_mm = float(np.max(np.linalg.norm(positions - positions.mean(axis=0), axis=1))) * 1000
        if spread_mm > p.max_spread_mm:
            return Done("not_found", f"unstable: detections spread {spread_mm:.2f} mm > {p.max_spread_mm:g} mm")
        tag2base = average_poses(self._tag2base)
        port2base = tag2base @ invert(self._tag2port)
        tilt = cover_tilt_deg(tag2base)
        ctx.blackboard["tag2base"] = tag2base
        ctx.blackboard["port2base"] = port2base
        ctx.blackboard["cover_tilt_deg"] = tilt
        ctx.publish(tm.Transform("world/estimated/port", port2base, axis_length_m=0.05))
        ctx.publish(tm.Transform("world/estimated/tag", tag2base, axis_length_m=0.02))
        ctx.publish(tm.Scalars("plots/perception/cover_tilt_deg", [tilt], ("estimated tilt deg",)))
        x, y, z = port2base[:3, 3]
        return Done("found", f"port at ({x:.4f}, {y:.4f}, {z:.4f}) m, cover tilt {tilt:.2f} deg, "
                             f"{len(self._tag2base)} frames within {spread_mm:.2f} mm")


def _detect(pending: PendingFrame | None, robot: Any, tag: TagParams, prior: FloatArray | None
            ) -> tuple[CameraFrame, Any, Any, PerceptionError | None]:
    """One frame and its detection: ``(frame, perception camera, detection or None, the
    detector's error or None)``. Waits for the frame (``pending``, else ``robot.capture()``)."""
    frame = pending.result(FRAME_TIMEOUT_S) if pending is not None else robot.capture()
    camera = perception_camera(frame.intrinsics)
    try:
        det = tag_detector(tag).detect(frame_image(frame), camera, predicted_tag2camera=prior)
    except PerceptionError as exc:
        return frame, camera, None, exc
    return frame, camera, det, None
