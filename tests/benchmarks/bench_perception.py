"""Benchmark: tag localisation (accuracy, latency), calibration, on synthetic and real images.

Run: ``.venv/bin/python tests/benchmarks/bench_perception.py [--quick]`` (about a minute).
Latencies are reported as ratios against baselines run in this process (ArUco detection,
full-frame SIFT), since absolute times on these machines vary by +-30 %. The chessboard photos
are in the repository (``tests/data/real-images``); the graffiti sections are skipped when
``../shared/data/real-images/graf`` is absent. ``--quick`` (the test suite's mode): 3 views
instead of 100, 3 latency frames instead of 40 on the synthetic background only, 6 chessboard
photos, 2 hand-eye trials instead of 30; every section and every detector runs.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np

from perception.calibration import Chessboard, calibrate_camera, calibrate_hand_eye_methods
from perception.calibration.eye_in_hand import board_poses
from perception.calibration.intrinsics import BoardView
from perception.calibration.synthetic import synthetic_hand_eye_scene
from perception.camera import CameraIntrinsics
from perception.errors import TagNotFound
from perception.geometry import matrix_from_rotvec_translation, pose_error
from perception.images import list_images, load_image
from perception.tag import ArucoTagDetector, FeatureTagDetector, evaluate_tag_accuracy
from perception.tag.homography import apply_homography, template_corners_px
from perception.tag.synthetic import (
    make_background,
    make_tag_template,
    random_tag_pose,
    random_tag_views,
    render_tag_view,
)

REPO = Path(__file__).resolve().parents[2]
REAL = REPO / "tests" / "data" / "real-images"  # OpenCV's samples (chessboard, box)
GRAF = (REPO / "../shared/data/real-images/graf").resolve()  # outside the repository (unclear licence)
CAMERA = CameraIntrinsics.pinhole(600.0)
Rows = list[tuple[str, str, str]]


class FourCornerEpnp:
    """The paper's pipeline as a baseline: SIFT homography, its 4 corners, EPnP alone."""

    def __init__(self, template: np.ndarray) -> None:
        self.detector = FeatureTagDetector(template, refine=False, search_scale=1.0)
        self.corners_m = self.detector.geometry.corners_m()

    def detect(self, image, camera, roi_px=None, predicted_tag2camera=None):
        match = self.detector.match(image)
        _, rvec, tvec = cv2.solvePnP(self.corners_m, match.corners_px, camera.camera_matrix_px, None, flags=cv2.SOLVEPNP_EPNP)
        pose = matrix_from_rotvec_translation(rvec.ravel(), tvec.ravel())
        return type("Detection", (), {"tag2camera": pose, "corners_px": match.corners_px})()


def synthetic_accuracy(template: np.ndarray, count: int = 100) -> Rows:
    print(f"\n-- synthetic tag views: {count} random views, f = 600 px, 640x480, tag 34x24 mm at 0.2 m, "
          "tilt <= 30 deg,")
    print("   blur 0.6 px, noise 2 grey levels (errors: median / p95 / max)")
    views = random_tag_views(template, count, CAMERA, seed=101)
    images, truths, corners = [v.image for v in views], [v.tag2camera for v in views], [v.corners_px for v in views]
    rows: Rows = []
    detectors = [
        ("default (SIFT, coarse-to-fine, ECC, grid PnP)", FeatureTagDetector(template), None),
        ("default with a prior (ROI)", FeatureTagDetector(template), truths),
        ("ORB full frame + ECC", FeatureTagDetector(template, detector="orb", search_scale=1.0), None),
        ("SIFT, no ECC (uncertainty-gated)", FeatureTagDetector(template, refine=False), None),
        ("paper baseline: SIFT H, 4 corners, EPnP", FourCornerEpnp(template), None),
    ]
    for name, detector, prior in detectors:
        report = evaluate_tag_accuracy(detector, images, truths, CAMERA, corners, priors=prior)
        print(f"{name:48s} detected {report.detected:3d}/{count}  pos mm {report.position_error_mm}  "
              f"rot deg {report.rotation_error_deg}  corners px {report.corner_error_px}")
        if name.startswith("default ("):
            rows.append((f"tag position error, {count} views (max)", f"{report.position_error_mm.max:.3f} mm "
                         f"(median {report.position_error_mm.median:.3f})", "<= 1 mm"))
            rows.append((f"tag rotation error, {count} views (max)", f"{report.rotation_error_deg.max:.3f} deg "
                         f"(median {report.rotation_error_deg.median:.3f})", "<= 0.5 deg"))
    print("\n-- ArUco 24 mm (DICT_4X4_50 id 7, printed with a 4 mm white margin), same view distribution")
    aruco = ArucoTagDetector(24.0, marker_id=7)
    printed = cv2.copyMakeBorder(aruco.marker_image(7, 240), 40, 40, 40, 40, cv2.BORDER_CONSTANT, value=255)
    marker_views = random_tag_views(printed, count, CAMERA, seed=101, tag_size_mm=(32.0, 32.0))
    offset = matrix_from_rotvec_translation(np.zeros(3), [0.004, 0.004, 0.0])
    marker_truths = [v.tag2camera @ offset for v in marker_views]
    marker_corners = [CAMERA.project(aruco.geometry.corners_m() @ t[:3, :3].T + t[:3, 3]) for t in marker_truths]
    for name, detector in [("ArUco + ECC (default)", aruco),
                           ("ArUco, OpenCV sub-pixel corners only", ArucoTagDetector(24.0, 7, refine=False, max_rotation_std_deg=5.0))]:
        report = evaluate_tag_accuracy(detector, [v.image for v in marker_views], marker_truths, CAMERA, marker_corners)
        print(f"{name:48s} detected {report.detected:3d}/{count}  pos mm {report.position_error_mm}  "
              f"rot deg {report.rotation_error_deg}  corners px {report.corner_error_px}")
    print(f"\n-- harder: {count} views at 0.3 m, tilt <= 45 deg, blur 1.0 px, noise 5 grey levels")
    hard = random_tag_views(template, count, CAMERA, seed=202, distance_m=0.3, max_tilt_deg=45.0, blur_sigma_px=1.0,
                            noise_sigma=5.0)
    for name, detector in [("default", FeatureTagDetector(template)),
                           ("default + affine_tilts=(1.41,) (ASIFT views)", FeatureTagDetector(template, affine_tilts=(np.sqrt(2.0),)))]:
        report = evaluate_tag_accuracy(detector, [v.image for v in hard], [v.tag2camera for v in hard], CAMERA, [v.corners_px for v in hard])
        print(f"{name:48s} detected {report.detected:3d}/{count}  pos mm {report.position_error_mm}  "
              f"rot deg {report.rotation_error_deg}"
              + (f"  failures {report.failures}" if report.failures else ""))
    return rows


def latency(template: np.ndarray, count: int = 40, photo_background: bool = True) -> Rows:
    print(f"\n-- latency per 640x480 frame (median of {count} frames; ratio to ArUco on the same frames)")
    rng = np.random.default_rng(5)
    backgrounds = {"smooth synthetic background": None}
    if GRAF.is_dir() and photo_background:
        backgrounds["graffiti photo background"] = cv2.resize(load_image(GRAF / "graf2.png"), (640, 480))
    aruco = ArucoTagDetector(24.0, marker_id=7)
    marker = cv2.copyMakeBorder(aruco.marker_image(7, 240), 40, 40, 40, 40, cv2.BORDER_CONSTANT, value=255)
    rows: Rows = []
    for label, background in backgrounds.items():
        frames, marker_frames = [], []
        for _ in range(count):
            pose = random_tag_pose(rng, CAMERA)
            bg = background if background is not None else make_background((640, 480), rng)
            frames.append(render_tag_view(template, pose, CAMERA, background=bg, blur_sigma_px=0.6, noise_sigma=2.0, rng=rng))
            marker_frames.append(render_tag_view(marker, pose, CAMERA, (32.0, 32.0), bg, 0.6, 2.0, rng))
        candidates = [
            ("ArUco (+ECC refinement)", aruco, marker_frames, False),
            ("SIFT full frame, full resolution", FeatureTagDetector(template, search_scale=1.0), frames, False),
            ("default: SIFT coarse-to-fine, no prior", FeatureTagDetector(template), frames, False),
            ("default with a prior (ROI)", FeatureTagDetector(template), frames, True),
            ("ORB full frame", FeatureTagDetector(template, detector="orb", search_scale=1.0), frames, False),
            ("default + affine_tilts, no prior", FeatureTagDetector(template, affine_tilts=(np.sqrt(2.0),)), frames, False),
            ("default + affine_tilts, prior", FeatureTagDetector(template, affine_tilts=(np.sqrt(2.0),)), frames, True),
        ]
        times: dict[str, float] = {}
        for name, detector, views, use_prior in candidates:
            samples = []
            for view in views:
                prior = view.tag2camera @ matrix_from_rotvec_translation([0.0, 0.03, 0.0], [0.004, -0.004, 0.0]) if use_prior else None
                start = time.perf_counter()
                try:
                    detector.detect(view.image, CAMERA, predicted_tag2camera=prior)
                except TagNotFound:
                    pass
                samples.append((time.perf_counter() - start) * 1000.0)
            times[name] = float(np.median(samples))
        base = times["ArUco (+ECC refinement)"]
        print(f"  {label}:")
        for name, value in times.items():
            print(f"    {name:42s} {value:7.2f} ms   x{value / base:5.2f} ArUco   x{value / times['SIFT full frame, full resolution']:5.2f} full SIFT")
        rows.append((f"latency / ArUco, prior ({label.split()[0]})", f"{times['default with a prior (ROI)'] / base:.2f} "
                     f"({times['default with a prior (ROI)']:.1f} ms)", "<= 20 ms"))
        rows.append((f"latency / ArUco, no prior ({label.split()[0]})", f"{times['default: SIFT coarse-to-fine, no prior'] / base:.2f} "
                     f"({times['default: SIFT coarse-to-fine, no prior']:.1f} ms)", "<= 20 ms"))
    return rows


def real_images(photos: int = 13) -> Rows:
    rows: Rows = []
    if not GRAF.is_dir():
        print(f"\n-- graffiti photos: skipped ({GRAF} not found; not in the repository: unclear licence)")
    else:
        rows += graffiti()
    rows += chessboard(photos)
    return rows


def graffiti() -> Rows:
    rows: Rows = []
    print("\n-- graf: crop of graf1 as the template; corner error against the ground-truth homography (px)")
    graf1 = load_image(GRAF / "graf1.png")
    for crop, options in [((250, 150, 550, 450), {}), ((400, 300, 500, 370), {}), ((400, 300, 500, 370), {"affine_tilts": (np.sqrt(2.0),)})]:
        x0, y0, x1, y1 = crop
        detector = FeatureTagDetector(graf1[y0:y1, x0:x1], **options)
        for index in (2, 3):
            corners = template_corners_px((x1 - x0, y1 - y0)) + np.array([x0, y0])
            truth = apply_homography(np.loadtxt(GRAF / f"H1to{index}p"), corners)
            try:
                match = detector.match(load_image(GRAF / f"graf{index}.png"))
                errors = np.linalg.norm(match.corners_px - truth, axis=1)
                text = f"max {errors.max():.2f}  median {np.median(errors):.2f}  ({match.inlier_count} inliers)"
                if crop == (250, 150, 550, 450):
                    rows.append((f"graf{index} corner error (300 px crop)", f"{errors.max():.2f} px max", "<= 2 px"))
            except TagNotFound as error:
                text = f"not found: {error.detail}"
            print(f"  crop {crop} {options or ''} graf{index}: {text}")
    return rows


def chessboard(photos: int) -> Rows:
    rows: Rows = []
    files = list_images(REAL / "chessboard")[:photos]
    print(f"\n-- chessboard: calibrateCamera on {len(files)} of the 13 photos, unit squares")
    result = calibrate_camera([load_image(f) for f in files], Chessboard((9, 6), 1.0))
    k = result.intrinsics.camera_matrix_px
    print(f"  views {len(result.used)}  RMS {result.intrinsics.rms_px:.4f} px  fx {k[0, 0]:.2f} fy {k[1, 1]:.2f} cx {k[0, 2]:.2f} "
          f"cy {k[1, 2]:.2f}  k1 {result.intrinsics.dist_coeffs[0]:.4f}")
    rows.append((f"chessboard RMS / fx / fy / cx / cy ({len(files)} photos)",
                 f"{result.intrinsics.rms_px:.3f} / {k[0, 0]:.2f} / {k[1, 1]:.2f} / {k[0, 2]:.2f} / {k[1, 2]:.2f}",
                 "0.409 / 536.07 / 536.02 / 342.37 / 235.54 (13 photos)"))
    return rows


def hand_eye(trials: int = 30) -> Rows:
    print("\n-- hand-eye, synthetic: 9x6 board (25 mm), f = 600 px, corner noise 0.5 px, robot noise 0.1 mm / 0.02 deg")
    print(f"   per axis, {trials} trials (median / p90 of the error against the truth; "
          "spread = implied board pose RMS)")
    board = Chessboard((9, 6), 25.0)
    rows: Rows = []
    for poses in (20, 10):
        table: dict[str, list] = {}
        for seed in range(trials):
            scene = synthetic_hand_eye_scene(board, CAMERA, poses=poses, seed=seed)
            views = [BoardView(str(i), c) for i, c in enumerate(scene.corners_px)]
            for name, result in calibrate_hand_eye_methods(scene.flange2base, board_poses(views, board, CAMERA)).items():
                t, r = pose_error(result.camera2flange, scene.camera2flange)
                table.setdefault(name, []).append((t * 1000.0, r, result.spread.translation_rms_mm, result.spread.rotation_rms_deg))
        print(f"  {poses} poses:")
        for name, values in table.items():
            v = np.array(values)
            print(f"    {name:11s} translation {np.median(v[:, 0]):.3f} / {np.percentile(v[:, 0], 90):.3f} mm   "
                  f"rotation {np.median(v[:, 1]):.4f} / {np.percentile(v[:, 1], 90):.4f} deg   "
                  f"spread {np.median(v[:, 2]):.3f} mm {np.median(v[:, 3]):.4f} deg")
            if poses == 20:
                rows.append((f"hand-eye {name} (20 poses, median)", f"{np.median(v[:, 0]):.2f} mm / {np.median(v[:, 1]):.3f} deg",
                             "~0.4 mm / 0.06 deg" if name != "andreff" else "2-3x worse in translation"))
    return rows


def main(quick: bool = False) -> Rows:
    """Run every section (``quick``: fewer views, frames, photos and trials), print details,
    return rows (measure, value, target)."""
    template = make_tag_template(340, 240, seed=0)
    rows: Rows = []
    rows += synthetic_accuracy(template, 3 if quick else 100)
    rows += latency(template, 3 if quick else 40, photo_background=not quick)
    rows += real_images(6 if quick else 13)
    rows += hand_eye(2 if quick else 30)
    return rows


if __name__ == "__main__":
    for measure, value, target in main(quick="--quick" in sys.argv[1:]):
        print(f"{measure:45s} {value:40s} {target}")
