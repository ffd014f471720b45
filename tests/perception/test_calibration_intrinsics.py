"""Intrinsics from the real chessboard photos, and the intrinsics YAML file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.calibration import Chessboard, calibrate_camera, load_intrinsics, save_intrinsics
from perception.camera import CameraIntrinsics
from perception.errors import CalibrationError, FileFormatError
from perception.images import list_images, load_image


@pytest.fixture(scope="module")
def chessboard_calibration(chessboard_dir: Path):
    files = list_images(chessboard_dir)
    return calibrate_camera([load_image(f) for f in files], Chessboard((9, 6), 1.0), [f.name for f in files])


def test_reproduces_known_result(chessboard_calibration) -> None:
    # README: calibrateCamera, unit squares, 5 terms: RMS 0.409, fx 536.07, fy 536.02, cx 342.37, cy 235.54, k1 -0.265
    k = chessboard_calibration.intrinsics
    assert len(chessboard_calibration.used) == 13 and not chessboard_calibration.rejected
    assert k.rms_px == pytest.approx(0.409, abs=0.005)
    assert k.camera_matrix_px[0, 0] == pytest.approx(536.07, abs=0.5)
    assert k.camera_matrix_px[1, 1] == pytest.approx(536.02, abs=0.5)
    assert k.camera_matrix_px[0, 2] == pytest.approx(342.37, abs=0.5)
    assert k.camera_matrix_px[1, 2] == pytest.approx(235.54, abs=0.5)
    assert k.dist_coeffs[0] == pytest.approx(-0.265, abs=0.005)
    assert k.image_size_px == (640, 480)
    assert np.median(chessboard_calibration.per_view_rms_px) < 0.4


def test_square_size_scales_only_the_extrinsics(chessboard_dir: Path, chessboard_calibration) -> None:
    files = list_images(chessboard_dir)[:8]
    images = [load_image(f) for f in files]
    unit = calibrate_camera(images, Chessboard((9, 6), 1.0))
    big = calibrate_camera(images, Chessboard((9, 6), 25.0))
    np.testing.assert_allclose(big.intrinsics.camera_matrix_px, unit.intrinsics.camera_matrix_px, rtol=1e-6)
    np.testing.assert_allclose(big.board2camera[0][:3, 3], 25.0 * unit.board2camera[0][:3, 3], rtol=1e-5)


def test_wrong_board_size_is_a_calibration_error(chessboard_dir: Path) -> None:
    files = list_images(chessboard_dir)[:6]
    # OpenCV alone finds an 8x6 pattern inside the 9x6 board; the check names the real size
    with pytest.raises(CalibrationError, match=r"the 8x6 board was found in 0 of 6 images, need 5; 5 image\(s\) show a larger board .*continue beyond.*check the board size"):
        calibrate_camera([load_image(f) for f in files], Chessboard((8, 6), 25.0), [f.name for f in files])


def test_yaml_round_trip(tmp_path: Path, chessboard_calibration) -> None:
    path = tmp_path / "K.yaml"
    save_intrinsics(path, chessboard_calibration.intrinsics, Chessboard((9, 6), 1.0), 13)
    text = path.read_text()
    assert "camera_matrix_px" in text and "dist_coeffs" in text and "rms_px" in text
    loaded = load_intrinsics(path)
    np.testing.assert_allclose(loaded.camera_matrix_px, chessboard_calibration.intrinsics.camera_matrix_px, rtol=1e-10)
    np.testing.assert_allclose(loaded.dist_coeffs, chessboard_calibration.intrinsics.dist_coeffs, rtol=1e-9, atol=1e-15)
    assert loaded.image_size_px == (640, 480) and loaded.rms_px == pytest.approx(chessboard_calibration.intrinsics.rms_px, rel=1e-5)


GOOD = """kind: camera_intrinsics
image_size_px: [640, 480]
camera_matrix_px:
- [600.0, 0.0, 319.5]
- [0.0, 600.0, 239.5]
- [0.0, 0.0, 1.0]
dist_coeffs: [0.0, 0.0, 0.0, 0.0, 0.0]
"""


@pytest.mark.parametrize(
    "text, message",
    [
        (GOOD.replace("- [0.0, 0.0, 1.0]\n", ""), r"K\.yaml:3:1: field 'camera_matrix_px': expected 3 x 3 numbers"),
        (GOOD.replace("[640, 480]", "[640]"), r"K\.yaml:2:1: field 'image_size_px'"),
        (GOOD.replace("dist_coeffs: [0.0, 0.0, 0.0, 0.0, 0.0]", "dist_coeffs: [0.0, 0.0, 0.0]"), r"field 'dist_coeffs': expected a list of 4 or 5"),
        (GOOD + "focal: 3\n", r"field 'focal': unknown field; allowed fields are"),
        (GOOD.replace("kind: camera_intrinsics", "kind: hand_eye"), r"field 'kind': expected 'camera_intrinsics'"),
        (GOOD.replace("600.0, 0.0, 319.5", "abc, 0.0, 319.5"), r"K\.yaml:4:4: field 'camera_matrix_px\[0\]\[0\]': expected a number, got 'abc'"),
        (GOOD.replace("[0.0, 600.0, 239.5]", "[0.0, -600.0, 239.5]"), r"field 'camera_matrix_px':.*fx, fy > 0"),
        ("kind: camera_intrinsics\n  bad: [\n", r"K\.yaml:\d+:\d+: invalid YAML"),
        (GOOD.replace("dist_coeffs: [0.0, 0.0, 0.0, 0.0, 0.0]\n", ""), r"missing field 'dist_coeffs'"),
    ],
)
def test_intrinsics_file_errors_name_file_field_and_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "K.yaml"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=message):
        load_intrinsics(path)


def test_missing_intrinsics_file(tmp_path: Path) -> None:
    with pytest.raises(FileFormatError, match=r"nothere\.yaml: camera intrinsics file not found"):
        load_intrinsics(tmp_path / "nothere.yaml")


def test_good_file_loads(tmp_path: Path) -> None:
    path = tmp_path / "K.yaml"
    path.write_text(GOOD)
    assert isinstance(load_intrinsics(path), CameraIntrinsics)
