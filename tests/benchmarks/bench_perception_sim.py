"""Benchmark: perception on the simulated cell, against its ground truth.

- Tag localisation (``perception.tag.evaluate_tag_accuracy``, default detector, no prior) in
  two view families, both with the mission's scene randomization (``missions/ev_charging.yaml``:
  port +-10 mm, +-3 deg, cover tilt +-5 deg; light and noise randomized):
  *close*: 100 views, 5 cells x 20, camera 0.18-0.22 m from the tag centre, within 25 deg of
  the tag normal, rolled +-15 deg, aim jittered +-10 mm (the mission's second look);
  *survey*: the mission's survey joints in 40 cells (seeds 0-39): tag ~0.33 m away, 10-17
  deg off its normal (the mission's first look). Truth: ``inv(cell.camera2base_true()) @
  truth().tag2base``. Errors are also printed by obliqueness: a small tag seen square-on has
  its tilt observable only to second order (a corner moves ~f (w/2)^2 / Z^2 = 4 px per
  radian of tilt at 0.2 m), so 0.1 px of corner error is ~1 deg there.
- Latency per 640x480 frame of the default detector as a ratio against OpenCV's ArUco
  detector (``cv2.aruco.ArucoDetector.detectMarkers``, default parameters) on the same views
  rendered by twin cells (same seed) printing an ArUco label (``tag.kind: aruco``).
- Hand-eye ``--sim`` calibration (20 views) over seeds 0-4, given and estimated intrinsics.
- The contact gate: the shipped model's regeneration (400 samples, seed 0, C = 10) and the
  shipped model on 400 fresh samples (seed 1) it never saw.

Run: ``.venv/bin/python tests/benchmarks/bench_perception_sim.py [--quick]`` (about 5 minutes).
``--quick`` (the test suite's mode): 2 close views of 1 cell, 2 survey cells, hand-eye from 5
views of 1 seed, the contact gate trained on 30 samples and tried on 10 (4 insertion episodes);
every section runs.

Joint moves between views go at up to 1 rad/s, slower where the TCP would pass the cell's
``max_tcp_speed_mps`` (the hardware layer refuses such a move and says which speed fits).
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import yaml

from hardware.errors import HardwareError, LimitViolation
from hardware.interface import MotionStatus, SafetyLimits
from hardware.sim import CellConfig, ChargingCell, tag_image
from hardware.sim.camera import intrinsics_from_settings
from hardware.transforms import invert, pose_from_pos_rpy
from perception.calibration import Chessboard, calibrate_eye_in_hand
from perception.camera import CameraIntrinsics
from perception.contact import load_contact_model
from perception.contact.training import train_contact_classifier
from perception.errors import TagNotFound
from perception.geometry import pose_error
from perception.tag import ArucoTagDetector, FeatureTagDetector, TagGeometry, evaluate_tag_accuracy
from skills.tools.contact_data import collect_contact_data
from skills.tools.handeye_sim import collect_sim_views, look_at, path_is_clear

REPO = Path(__file__).resolve().parents[2]
MISSION = yaml.safe_load((REPO / "missions" / "ev_charging.yaml").read_text())
SETTINGS = MISSION["robot"]["settings"]["sim"]
SURVEY_Q = np.array(MISSION["root"]["states"]["open_cover"]["states"]["survey"]["params"]["q_rad"])
Rows = list[tuple[str, str, str]]


class Views:
    """Frames (BGR), their aruco twins, true ``tag2camera`` (4x4, m) and view geometry."""

    def __init__(self) -> None:
        self.frames: list[np.ndarray] = []
        self.aruco_frames: list[np.ndarray] = []
        self.truths: list[np.ndarray] = []
        self.distance_m: list[float] = []
        self.oblique_deg: list[float] = []

    def add(self, cell: ChargingCell, twin: ChargingCell | None) -> None:
        tag2camera = invert(cell.camera2base_true()) @ cell.truth().tag2base
        self.frames.append(cell.capture().image_rgb[:, :, ::-1].copy())
        if twin is not None:
            self.aruco_frames.append(twin.capture().image_rgb[:, :, ::-1].copy())
        self.truths.append(tag2camera)
        centre = tag2camera[:3, :3] @ np.array([0.017, 0.012, 0.0]) + tag2camera[:3, 3]
        self.distance_m.append(float(np.linalg.norm(centre)))
        self.oblique_deg.append(float(np.degrees(np.arccos(np.clip(tag2camera[2, 2], -1, 1)))))  # tag z (into the cover) vs the optical axis


def _config(kind: str = "texture") -> CellConfig:
    cfg = CellConfig.model_validate(SETTINGS)
    return cfg.model_copy(update={"tag": cfg.tag.model_copy(update={"kind": kind})})


def _move(cells: list[ChargingCell], q: np.ndarray) -> bool:
    for cell in cells:
        move_joints_within_limits(cell, q)
        if cell.run_until_settled(timeout_s=20.0) is not MotionStatus.DONE:
            return False
        cell.run(0.2)
    return True


def move_joints_within_limits(cell: ChargingCell, q: np.ndarray, speed_radps: float = 1.0) -> None:
    """Start a joint move at ``speed_radps``, or at the speed the hardware layer says keeps the
    TCP under ``max_tcp_speed_mps`` when that is lower (its LimitViolation names it)."""
    try:
        cell.robot.move_joints(q, speed_radps, 2.0)
    except LimitViolation as error:
        safe = re.search(r"speed_radps <= ([0-9.]+) rad/s", str(error))
        if safe is None:
            raise
        cell.robot.move_joints(q, 0.95 * float(safe.group(1)), 2.0)


def close_views(seeds: range, per_seed: int) -> Views:
    """Views 0.18-0.22 m from the tag, within 25 deg of its normal (see the module docstring)."""
    views = Views()
    cfg, twin_cfg = _config(), _config("aruco")
    mount = cfg.camera.camera2flange
    camera2flange = pose_from_pos_rpy(mount.xyz_m, np.radians(mount.rpy_deg))
    limits = SafetyLimits(max_joint_speed_radps=1.5)
    for seed in seeds:
        rng = np.random.default_rng(1000 + seed)
        with ChargingCell(cfg, seed, limits) as cell, ChargingCell(twin_cfg, seed, limits) as twin:
            tag2base, port2base = cell.truth().tag2base, cell.truth().port2base
            centre = tag2base[:3, :3] @ np.array([0.017, 0.012, 0.0]) + tag2base[:3, 3]
            normal = -tag2base[:3, 2]
            got = 0
            while got < per_seed:
                tilt, azimuth = np.radians(25.0) * np.sqrt(rng.uniform()), rng.uniform(0, 2 * np.pi)
                u = np.cross(normal, [0.0, 0.0, 1.0])
                u /= np.linalg.norm(u)
                direction = np.cos(tilt) * normal + np.sin(tilt) * (np.cos(azimuth) * u + np.sin(azimuth) * np.cross(normal, u))
                aim = centre + tag2base[:3, :2] @ rng.uniform(-0.01, 0.01, 2)
                camera2base = look_at(centre + rng.uniform(0.18, 0.22) * direction, aim, np.radians(rng.uniform(-15, 15)))
                tcp2base = camera2base @ invert(camera2flange) @ cell.robot.tcp2flange
                q_now = cell.robot.state().q_rad
                try:
                    q = cell.kinematics.ik(tcp2base, q_now).q_rad
                except HardwareError:
                    continue
                if not path_is_clear(cell.kinematics, q_now, q, camera2flange, port2base, 0.05, 24) or not _move([cell, twin], q):
                    continue
                views.add(cell, twin)
                got += 1
    return views


def survey_views(seeds: range) -> Views:
    """The mission's survey joints, one view per randomized cell."""
    views = Views()
    for seed in seeds:
        with ChargingCell(_config(), seed) as cell:
            if _move([cell], SURVEY_Q):
                views.add(cell, None)
    return views


def tag_accuracy(name: str, views: Views, detector: FeatureTagDetector, camera: CameraIntrinsics, target: bool) -> Rows:
    report = evaluate_tag_accuracy(detector, views.frames, views.truths, camera)
    n = len(views.frames)
    print(f"  {name}: {n} views, distance {min(views.distance_m):.3f}-{max(views.distance_m):.3f} m, obliqueness "
          f"{np.median(views.oblique_deg):.1f} deg median ({min(views.oblique_deg):.1f}-{max(views.oblique_deg):.1f})")
    print(f"    detected {report.detected}/{n}  position mm {report.position_error_mm}  rotation deg {report.rotation_error_deg}"
          + (f"  failures {dict(report.failures)}" if report.failures else ""))
    oblique = np.array(views.oblique_deg)
    for low, high in ((0.0, 10.0), (10.0, 20.0), (20.0, 90.0)):
        index = [i for i in range(n) if low <= oblique[i] < high]
        if index:
            part = evaluate_tag_accuracy(detector, [views.frames[i] for i in index], [views.truths[i] for i in index], camera)
            print(f"      obliqueness {low:2.0f}-{high:2.0f} deg: {len(index):3d} views, rotation deg {part.rotation_error_deg}, "
                  f"position mm {part.position_error_mm}")
    label = "target" if target else "info: the mission looks again from 0.12 m"
    return [(f"sim tag position, {name} (max)", f"{report.position_error_mm.max:.3f} mm (median {report.position_error_mm.median:.3f}, "
             f"{report.detected}/{n} found)", "<= 1 mm" if target else label),
            (f"sim tag rotation, {name} (max)", f"{report.rotation_error_deg.max:.3f} deg (median {report.rotation_error_deg.median:.3f})",
             "<= 0.5 deg" if target else label)]


def _median_ms(function, frames: list[np.ndarray]) -> float:
    samples = []
    for frame in frames:
        start = time.perf_counter()
        try:
            function(frame)
        except TagNotFound:
            pass
        samples.append((time.perf_counter() - start) * 1000.0)
    return float(np.median(samples))


def latency(views: Views, detector: FeatureTagDetector, camera: CameraIntrinsics) -> Rows:
    opencv = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), cv2.aruco.DetectorParameters())
    ours = ArucoTagDetector(19.2, 7, marker_offset_mm=(7.4, 2.4))
    found = sum(1 for frame in views.aruco_frames if (ids := opencv.detectMarkers(frame)[1]) is not None and 7 in ids.ravel())
    base = _median_ms(opencv.detectMarkers, views.aruco_frames)
    times = {"OpenCV ArUco detectMarkers (aruco frames)": base,
             "ArucoTagDetector + ECC (aruco frames)": _median_ms(lambda f: ours.detect(f, camera), views.aruco_frames),
             "default: SIFT coarse-to-fine, no prior (tag frames)": _median_ms(lambda f: detector.detect(f, camera), views.frames)}
    print(f"  latency per 640x480 frame, median of {len(views.frames)} (OpenCV found marker 7 in {found}/{len(views.aruco_frames)})")
    for name, value in times.items():
        print(f"    {name:52s} {value:7.2f} ms  x{value / base:5.2f}")
    aruco = evaluate_tag_accuracy(ours, views.aruco_frames, views.truths, camera)
    print(f"    ArucoTagDetector accuracy on the aruco frames: detected {aruco.detected}  position mm {aruco.position_error_mm}  "
          f"rotation deg {aruco.rotation_error_deg}")
    default = times["default: SIFT coarse-to-fine, no prior (tag frames)"]
    return [("sim latency default / OpenCV ArUco", f"{default / base:.1f} ({default:.1f} ms vs {base:.1f} ms)", "<= 20 ms")]


def hand_eye(seeds: range, count: int = 20) -> Rows:
    print(f"\n-- hand-eye --sim, {count} views: error against the true mount (rotation deg / translation mm)")
    errors: dict[tuple[str, bool], list[tuple[float, float]]] = {}
    for seed in seeds:
        views = collect_sim_views(count, seed)
        camera = CameraIntrinsics(views.camera_matrix_px, views.dist_coeffs, views.image_size_px)
        board = Chessboard(views.board_inner_corners, views.board_square_mm)
        for estimate in (False, True):
            result = calibrate_eye_in_hand(views.images, views.names, views.flange2base, board, None if estimate else camera)
            cells = []
            for method, entry in result.results.items():
                error_m, error_deg = pose_error(entry.camera2flange, views.camera2flange_true)
                errors.setdefault((method, estimate), []).append((error_deg, error_m * 1000))
                cells.append(f"{method} {error_deg:.3f}/{error_m * 1000:.2f}")
            print(f"  seed {seed} {'estimated K' if estimate else 'camera K   '} views {len(result.used)}: {'  '.join(cells)}")
    rows: Rows = []
    for (method, estimate), values in errors.items():
        deg, mm = np.array(values).T
        label = f"hand-eye sim {method}{' (K estimated)' if estimate else ''}, {len(seeds)} seeds (max)"
        target = "<= 0.1 deg, <= 0.5 mm" if method != "andreff" and not estimate else "info"
        rows.append((label, f"{deg.max():.3f} deg / {mm.max():.2f} mm (median {np.median(deg):.3f} / {np.median(mm):.2f})", target))
    return rows


def contact(samples: int = 400, fresh_samples: int = 400) -> Rows:
    print("\n-- contact gate on simulated insertions")
    data = collect_contact_data(samples, 0)
    report = train_contact_classifier(data.wrenches, data.labels, 1.0, 10.0)
    print(f"  regeneration of skills/data/contact_svm.skops ({samples} samples, seed 0, sigma 1, C 10):")
    print("    " + report.summary().replace("\n", "\n    "))
    fresh = collect_contact_data(fresh_samples, 1)
    shipped = load_contact_model(REPO / "skills" / "data" / "contact_svm.skops")
    predicted = shipped.predict(fresh.wrenches)
    accuracy = float(np.mean(predicted == fresh.labels))
    confusion = [[int(np.sum((fresh.labels == t) & (predicted == p))) for p in (0, 1)] for t in (0, 1)]
    print(f"  shipped model on {fresh_samples} fresh samples (seed 1, {fresh.episodes} episodes): "
          f"accuracy {accuracy:.3f}, confusion {confusion}")
    return [(f"contact CV accuracy (sim, {samples}, C 10)", f"{report.cv_accuracy:.3f} {report.confusion.tolist()}",
             ">= 0.95"),
            ("shipped gate on fresh sim episodes", f"{accuracy:.3f} {confusion}", "info (held out)")]


def main(quick: bool = False) -> Rows:
    """Run every section (``quick``: see the module docstring), print details, return rows."""
    k = intrinsics_from_settings(_config().camera)
    camera = CameraIntrinsics(np.asarray(k.camera_matrix, float), np.asarray(k.dist_coeffs, float), (k.width_px, k.height_px))
    detector = FeatureTagDetector(cv2.cvtColor(np.asarray(tag_image(_config())), cv2.COLOR_RGB2GRAY), TagGeometry(34.0, 24.0))
    print("-- tag localisation on the simulated cell (default detector, no prior; errors median / p95 / max)")
    start = time.perf_counter()
    close = close_views(range(1), 2) if quick else close_views(range(5), 20)
    survey = survey_views(range(2) if quick else range(40))
    print(f"  ({time.perf_counter() - start:.0f} s to drive and render the views)")
    rows = tag_accuracy("close (0.18-0.22 m, <= 25 deg)", close, detector, camera, True)
    rows += tag_accuracy("survey pose (mission's first look)", survey, detector, camera, False)
    rows += latency(close, detector, camera)
    rows += hand_eye(range(1), 5) if quick else hand_eye(range(5))
    rows += contact(30, 10) if quick else contact(400, 400)
    return rows


if __name__ == "__main__":
    for row in main(quick="--quick" in sys.argv[1:]):
        print(" | ".join(row))
