"""Eye-in-hand calibration on synthetic data with known ground truth, and its files."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from perception.calibration import (
    Chessboard, board_spread, calibrate_eye_in_hand, calibrate_hand_eye, calibrate_hand_eye_methods, load_hand_eye,
    load_robot_poses, save_hand_eye, save_robot_poses,
)
from perception.calibration.eye_in_hand import board_poses
from perception.calibration.intrinsics import BoardView
from perception.calibration.synthetic import render_board_view, synthetic_hand_eye_scene
from perception.camera import CameraIntrinsics
from perception.errors import CalibrationError, FileFormatError, InvalidInput
from perception.geometry import invert_transform, matrix_from_rotvec_translation, pose_error

CAMERA = CameraIntrinsics.pinhole(600.0)
BOARD = Chessboard((9, 6), 25.0)
TRIALS = 12


@pytest.fixture(scope="module")
def errors_by_method() -> dict[str, np.ndarray]:
    """Per method and trial: (translation error mm, rotation error deg, spread mm, spread deg)."""
    table: dict[str, list] = {}
    for seed in range(TRIALS):
        # 20 poses, 0.5 px corner noise, robot noise 0.1 mm / 0.02 deg per axis
        scene = synthetic_hand_eye_scene(BOARD, CAMERA, poses=20, corner_noise_px=0.5, robot_noise_mm=0.1,
                                         robot_noise_deg=0.02, seed=seed)
        views = [BoardView(f"v{i}", corners) for i, corners in enumerate(scene.corners_px)]
        results = calibrate_hand_eye_methods(scene.flange2base, board_poses(views, BOARD, CAMERA), "all")
        for name, result in results.items():
            translation_m, rotation_deg = pose_error(result.camera2flange, scene.camera2flange)
            table.setdefault(name, []).append((translation_m * 1000, rotation_deg,
                                               result.spread.translation_rms_mm, result.spread.rotation_rms_deg))
    return {name: np.array(rows) for name, rows in table.items()}


@pytest.mark.parametrize("method", ["tsai", "park", "horaud", "daniilidis"])
def test_accurate_methods(errors_by_method: dict[str, np.ndarray], method: str) -> None:
    errors = errors_by_method[method]
    assert np.median(errors[:, 0]) < 0.5, f"{method}: median translation error {np.median(errors[:, 0]):.3f} mm"
    assert np.median(errors[:, 1]) < 0.1, f"{method}: median rotation error {np.median(errors[:, 1]):.4f} deg"


def test_andreff_is_worse_in_translation(errors_by_method: dict[str, np.ndarray]) -> None:
    andreff = np.median(errors_by_method["andreff"][:, 0])
    best = min(np.median(errors_by_method[m][:, 0]) for m in ("tsai", "park", "horaud", "daniilidis"))
    assert andreff > 2.0 * best
    assert np.median(errors_by_method["andreff"][:, 1]) < 0.1  # its rotation is as good


def test_spread_flags_a_wrong_calibration() -> None:
    scene = synthetic_hand_eye_scene(BOARD, CAMERA, seed=3)
    views = [BoardView(f"v{i}", corners) for i, corners in enumerate(scene.corners_px)]
    boards = board_poses(views, BOARD, CAMERA)
    good = board_spread(scene.flange2base, boards, scene.camera2flange)
    wrong = board_spread(scene.flange2base, boards, scene.camera2flange @ matrix_from_rotvec_translation([0.02, 0, 0.02], [0.003, 0, 0]))
    assert good.translation_rms_mm < 1.0 and good.rotation_rms_deg < 0.2
    assert wrong.translation_rms_mm > 2 * good.translation_rms_mm
    assert wrong.rotation_rms_deg > 2 * good.rotation_rms_deg


def test_degenerate_motion_is_refused() -> None:
    scene = synthetic_hand_eye_scene(BOARD, CAMERA, poses=6, seed=4)
    translated_only = [matrix_from_rotvec_translation(np.zeros(3), [0.4 + 0.01 * i, 0.0, 0.3]) for i in range(6)]
    with pytest.raises(CalibrationError, match="rotate at most"):
        calibrate_hand_eye(translated_only, [np.eye(4)] * 6)
    one_axis = [matrix_from_rotvec_translation([0.0, 0.0, 0.2 * i], [0.4, 0.0, 0.3]) for i in range(6)]
    with pytest.raises(CalibrationError, match="one axis"):
        calibrate_hand_eye(one_axis, [np.eye(4)] * 6)
    with pytest.raises(InvalidInput, match="expected one of tsai"):
        calibrate_hand_eye(scene.flange2base, [np.eye(4)] * 6, "magic")


def test_end_to_end_from_rendered_images_with_estimated_intrinsics() -> None:
    scene = synthetic_hand_eye_scene(BOARD, CAMERA, poses=15, seed=5)
    images = [render_board_view(BOARD, invert_transform(f @ scene.camera2flange) @ scene.board2base, CAMERA, seed=i)
              for i, f in enumerate(scene.flange2base_true)]
    names = [f"view{i:02d}.png" for i in range(len(images))]
    result = calibrate_eye_in_hand(images, names, scene.flange2base, BOARD, intrinsics=None, methods="all")
    assert result.intrinsics_estimated and len(result.used) >= 12
    np.testing.assert_allclose(result.intrinsics.camera_matrix_px[[0, 1], [0, 1]], [600.0, 600.0], atol=2.0)
    for name in ("tsai", "park", "horaud", "daniilidis"):
        translation_m, rotation_deg = pose_error(result.results[name].camera2flange, scene.camera2flange)
        assert translation_m < 0.5e-3 and rotation_deg < 0.1, name
    assert result.chosen.method in result.results


def test_hand_eye_file_round_trip_and_checks(tmp_path: Path) -> None:
    scene = synthetic_hand_eye_scene(BOARD, CAMERA, seed=6)
    views = [BoardView(f"v{i}", corners) for i, corners in enumerate(scene.corners_px)]
    results = calibrate_hand_eye_methods(scene.flange2base, board_poses(views, BOARD, CAMERA), "all")
    path = tmp_path / "camera2flange.yaml"
    save_hand_eye(path, results["park"], results)
    np.testing.assert_allclose(load_hand_eye(path), results["park"].camera2flange, atol=1e-11)
    text = path.read_text()
    assert "translation_m" in text and "rotvec_rad" in text and "board_spread" in text
    # a hand-edited translation that disagrees with the matrix is refused, naming the field and line
    lines = text.splitlines()
    index = next(i for i, line in enumerate(lines) if line.startswith("translation_m:"))
    lines[index] = "translation_m: [0.1, 0.2, 0.3]"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match=rf"camera2flange\.yaml:{index + 1}:\d+: field 'translation_m': .* disagrees"):
        load_hand_eye(path)


@pytest.mark.parametrize("suffix", [".csv", ".yaml"])
def test_robot_poses_round_trip(tmp_path: Path, suffix: str) -> None:
    scene = synthetic_hand_eye_scene(BOARD, CAMERA, poses=5, seed=7)
    poses = {f"view{i:02d}.png": pose for i, pose in enumerate(scene.flange2base)}
    path = tmp_path / f"poses{suffix}"
    save_robot_poses(path, poses)
    loaded = load_robot_poses(path)
    assert list(loaded) == list(poses)
    for name in poses:
        np.testing.assert_allclose(loaded[name], poses[name], atol=1e-8)


@pytest.mark.parametrize(
    "name, text, message",
    [
        ("p.csv", "image,x_m,y_m,z_m,rx_rad,ry_rad\na.png,1,2,3,0,0\n", r"p\.csv:1: missing column\(s\) rz_rad"),
        ("p.csv", "image,x_m,y_m,z_m,rx_rad,ry_rad,rz_rad\na.png,1,2,x,0,0,0\n", r"p\.csv:2: column 'z_m': expected a number, got 'x'"),
        ("p.csv", "# c\nimage,x_m,y_m,z_m,rx_rad,ry_rad,rz_rad\na.png,1,2,3,0,0,0\na.png,1,2,3,0,0,0\n", r"p\.csv:4: column 'image': 'a.png' appears twice"),
        ("p.yaml", "kind: robot_poses\nposes:\n- image: a.png\n  translation_m: [1, 2]\n  rotvec_rad: [0, 0, 0]\n",
         r"p\.yaml:4:3: field 'poses\[0\]\.translation_m': expected 3 numbers"),
        ("p.yaml", "kind: robot_poses\nposes:\n- image: a.png\n  flange2base: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]]\n",
         r"p\.yaml:4:\d+: field 'poses\[0\]\.flange2base': rotation block is not a proper rotation"),
        ("p.yaml", "kind: robot_poses\nposes:\n- image: a.png\n", r"field 'poses\[0\]': expected 'flange2base'"),
        ("p.txt", "x", r"unknown robot poses format '\.txt'"),
    ],
)
def test_robot_pose_file_errors(tmp_path: Path, name: str, text: str, message: str) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(FileFormatError, match=message):
        load_robot_poses(path)


def _bend(image: np.ndarray, strength: float) -> np.ndarray:
    """The image with strong barrel distortion about its centre: a board is still found in it,
    but its corners fit no pinhole view (as when part of a board is hidden or glared)."""
    height, width = image.shape[:2]
    v, u = np.mgrid[0:height, 0:width].astype(np.float32)
    x, y = (u - width / 2) / width, (v - height / 2) / width
    scale = 1 + strength * (x * x + y * y)
    return cv2.remap(image, (x * scale * width + width / 2).astype(np.float32),
                     (y * scale * width + height / 2).astype(np.float32), cv2.INTER_LINEAR)


@pytest.mark.parametrize("estimate", [False, True])
def test_a_view_with_disturbed_corners_is_left_out(estimate: bool) -> None:
    scene = synthetic_hand_eye_scene(BOARD, CAMERA, poses=12, seed=7)
    images = [render_board_view(BOARD, invert_transform(f @ scene.camera2flange) @ scene.board2base, CAMERA, seed=i)
              for i, f in enumerate(scene.flange2base_true)]
    images[2] = _bend(images[2], 0.6)  # corners 2.7 px RMS off any pinhole view
    names = [f"view{i:02d}.png" for i in range(len(images))]
    result = calibrate_eye_in_hand(images, names, scene.flange2base, BOARD, None if estimate else CAMERA, "all")
    assert "view02.png" in result.rejected and "view02.png" not in result.used
    assert any(reason.startswith("view02.png: board reprojection RMS") for reason in result.reasons)
    assert len(result.used) == 11
    for name in ("tsai", "park"):
        translation_m, rotation_deg = pose_error(result.results[name].camera2flange, scene.camera2flange)
        assert translation_m < 0.5e-3 and rotation_deg < 0.1, name
