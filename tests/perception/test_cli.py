"""The perception CLI commands, driven as the executive's CLI drives them: configure, parse, run."""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from perception.calibration import load_hand_eye, load_intrinsics, save_intrinsics, save_robot_poses
from perception.calibration.chessboard import Chessboard
from perception.calibration.synthetic import render_board_view, synthetic_hand_eye_scene
from perception.camera import CameraIntrinsics
from perception.cli import CalibrateCommand, CollectedViews, LocateTagCommand, TrainContactCommand
from perception.contact import load_contact_model, save_contact_csv
from perception.contact.synthetic import synthetic_contact_samples
from perception.geometry import invert_transform, pose_error
from perception.images import load_image

GRAF_CROP = (250, 150, 550, 450)


def run(command, argv: list[str]) -> tuple[int, str, str]:
    """Configure a fresh parser, parse ``argv``, run; returns (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    instance = command(stdout=out, stderr=err)
    parser = argparse.ArgumentParser(prog=f"chargehand {instance.name}")
    instance.configure(parser)
    code = instance.run(parser.parse_args(argv))
    return code, out.getvalue(), err.getvalue()


def test_commands_have_the_protocol() -> None:
    for command in (LocateTagCommand, CalibrateCommand, TrainContactCommand):
        instance = command()
        assert instance.name and "\n" not in instance.help and "examples:" in instance.description
        assert callable(instance.configure) and callable(instance.run)


@pytest.fixture()
def box_files(tmp_path: Path, box_dir: Path) -> dict[str, Path]:
    intrinsics = tmp_path / "K.yaml"
    save_intrinsics(intrinsics, CameraIntrinsics.pinhole(500.0, (512, 384)))
    return {"template": box_dir / "box.png", "image": box_dir / "box_in_scene.png", "intrinsics": intrinsics}


def test_locate_tag_text_json_and_annotation(tmp_path: Path, box_files: dict[str, Path]) -> None:
    base = ["--template", str(box_files["template"]), "--image", str(box_files["image"]),
            "--intrinsics", str(box_files["intrinsics"]), "--tag-size-mm", "130x90"]
    code, out, err = run(LocateTagCommand, base)
    assert code == 0, err
    assert "tag found (sift)" in out and "corner A" in out and "tag2camera" in out
    annotated = tmp_path / "annotated.png"
    code, out, err = run(LocateTagCommand, base + ["--json", "--annotate", str(annotated)])
    assert code == 0, err
    report = json.loads(out)
    corners = np.array([report["corners_px"][label] for label in "ABCD"])
    expected = np.array([[119, 161], [284, 175], [268, 298], [90, 272]], dtype=np.float64)  # the data README's
    assert np.linalg.norm(corners - expected, axis=1).max() < 6.0
    assert np.array(report["tag2camera"]).shape == (4, 4) and report["quality"]["refined"] is True
    assert report["distance_mm"] > 0 and report["quality"]["reprojection_error_px"] < 2.5
    assert load_image(annotated, grey=False).shape == (384, 512, 3)


def test_locate_tag_not_found_is_exit_1(tmp_path: Path, graf_dir: Path, box_files: dict[str, Path]) -> None:
    code, out, err = run(LocateTagCommand, ["--template", str(box_files["template"]), "--image", str(graf_dir / "graf1.png"),
                                            "--intrinsics", str(_pinhole_file(tmp_path, (800, 640))), "--json"])
    assert code == 1
    assert json.loads(out)["found"] is False
    assert err.startswith("chargehand locate-tag: ") and "tag not found" in err and err.count("\n") == 1


def test_locate_tag_refuses_a_pose_the_intrinsics_cannot_explain(tmp_path: Path, graf_dir: Path) -> None:
    # graf2 is matched fine, but with a guessed f = 800 px no rigid pose produces its homography
    x0, y0, x1, y1 = GRAF_CROP
    template = tmp_path / "template.png"
    cv2.imwrite(str(template), load_image(graf_dir / "graf1.png")[y0:y1, x0:x1])
    code, out, err = run(LocateTagCommand, ["--template", str(template), "--image", str(graf_dir / "graf2.png"),
                                            "--intrinsics", str(_pinhole_file(tmp_path, (800, 640))), "--json"])
    assert code == 1
    assert json.loads(out)["reason"] == "reprojection_error"


def _pinhole_file(folder: Path, size: tuple[int, int]) -> Path:
    path = folder / f"K{size[0]}.yaml"
    save_intrinsics(path, CameraIntrinsics.pinhole(800.0, size))
    return path


def test_locate_tag_aruco(tmp_path: Path) -> None:
    from perception.tag import ArucoTagDetector
    from perception.tag.synthetic import random_tag_views

    marker = cv2.copyMakeBorder(ArucoTagDetector().marker_image(3, 240), 40, 40, 40, 40, cv2.BORDER_CONSTANT, value=255)
    view = random_tag_views(marker, 1, seed=4, tag_size_mm=(32.0, 32.0))[0]
    image, intrinsics = tmp_path / "frame.png", tmp_path / "K.yaml"
    cv2.imwrite(str(image), view.image)
    save_intrinsics(intrinsics, CameraIntrinsics.pinhole(600.0))
    code, out, err = run(LocateTagCommand, ["--detector", "aruco", "--tag-size-mm", "24x24", "--marker-id", "3",
                                            "--image", str(image), "--intrinsics", str(intrinsics), "--json"])
    assert code == 0, err
    assert json.loads(out)["marker_id"] == 3


@pytest.mark.parametrize(
    "change, message",
    [
        ({"--template": "missing.png"}, "missing.png: image file not found"),
        ({"--image": "not_an_image.png"}, "not_an_image.png: not a readable image"),
        ({"--intrinsics": "bad.yaml"}, "bad.yaml:1:1: field 'kind': expected 'camera_intrinsics'"),
        ({"--intrinsics": "small.yaml"}, "image is 512x384 px but the intrinsics are for 640x480 px"),
        ({"--tag-size-mm": "34by24"}, "expected WIDTHxHEIGHT"),
        ({"--detector": "surf"}, "--detector: expected one of sift, orb, akaze, aruco"),
        ({"--roi": "1,2,3"}, "--roi: expected x0,y0,x1,y1"),
        ({"--annotate": "no_such_dir/out.png"}, "cannot write the annotated image"),
    ],
)
def test_locate_tag_invalid_input_is_exit_2(tmp_path: Path, box_files: dict[str, Path], change: dict[str, str], message: str) -> None:
    (tmp_path / "not_an_image.png").write_text("hello")
    (tmp_path / "bad.yaml").write_text("kind: something_else\n")
    save_intrinsics(tmp_path / "small.yaml", CameraIntrinsics.pinhole(600.0, (640, 480)))
    options = {"--template": str(box_files["template"]), "--image": str(box_files["image"]),
               "--intrinsics": str(box_files["intrinsics"]), "--tag-size-mm": "130x90"}
    for key, value in change.items():
        options[key] = value if key in ("--tag-size-mm", "--detector", "--roi") else str(tmp_path / value)
    code, out, err = run(LocateTagCommand, [item for pair in options.items() for item in pair])
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_calibrate_camera_on_real_chessboard(tmp_path: Path, chessboard_dir: Path) -> None:
    output = tmp_path / "K.yaml"
    code, out, err = run(CalibrateCommand, ["camera", "--images", str(chessboard_dir), "--board", "9x6", "--square-mm", "25", "-o", str(output)])
    assert code == 0, err
    assert "from 13 of 13 images" in out and "RMS reprojection error: 0.40" in out
    intrinsics = load_intrinsics(output)
    assert intrinsics.camera_matrix_px[0, 0] == pytest.approx(536.07, abs=0.5)
    assert yaml.safe_load(output.read_text())["board"] == {"inner_corners": [9, 6], "square_mm": 25.0}


@pytest.mark.parametrize(
    "argv_tail, message",
    [
        (["--board", "8x6"], "the 8x6 board was found in 0 of 13 images"),
        (["--board", "nine"], "board: expected COLUMNSxROWS"),
        (["--board", "9x6", "--images", "nowhere"], "nowhere: image folder not found"),
    ],
)
def test_calibrate_camera_invalid_input(tmp_path: Path, chessboard_dir: Path, argv_tail: list[str], message: str) -> None:
    argv = ["camera", "--images", str(chessboard_dir), "--square-mm", "25", "-o", str(tmp_path / "K.yaml")] + argv_tail
    argv = [str(tmp_path / a) if a == "nowhere" else a for a in argv]
    code, _, err = run(CalibrateCommand, argv)
    assert code == 2 and message in err and err.count("\n") == 1


@pytest.fixture(scope="module")
def hand_eye_folder(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    folder = tmp_path_factory.mktemp("handeye")
    board, camera = Chessboard((9, 6), 25.0), CameraIntrinsics.pinhole(600.0)
    scene = synthetic_hand_eye_scene(board, camera, poses=12, seed=2)
    poses = {}
    for index, (true_pose, recorded) in enumerate(zip(scene.flange2base_true, scene.flange2base)):
        name = f"view{index:02d}.png"
        image = render_board_view(board, invert_transform(true_pose @ scene.camera2flange) @ scene.board2base, camera, seed=index)
        cv2.imwrite(str(folder / name), image)
        poses[name] = recorded
    save_robot_poses(folder / "poses.csv", poses)
    save_intrinsics(folder / "K.yaml", camera)
    return folder, scene.camera2flange


def test_calibrate_hand_eye(tmp_path: Path, hand_eye_folder: tuple[Path, np.ndarray]) -> None:
    folder, truth = hand_eye_folder
    output = tmp_path / "camera2flange.yaml"
    code, out, err = run(CalibrateCommand, ["hand-eye", "--images", str(folder), "--poses", str(folder / "poses.csv"),
                                            "--board", "9x6", "--square-mm", "25", "--intrinsics", str(folder / "K.yaml"),
                                            "--method", "all", "-o", str(output)])
    assert code == 0, err
    for method in ("tsai", "park", "horaud", "daniilidis", "andreff"):
        assert method in out
    translation_m, rotation_deg = pose_error(load_hand_eye(output), truth)
    assert translation_m < 1e-3 and rotation_deg < 0.2
    assert set(yaml.safe_load(output.read_text())["methods"]) == {"tsai", "park", "horaud", "daniilidis", "andreff"}


def test_calibrate_hand_eye_invalid_input(tmp_path: Path, hand_eye_folder: tuple[Path, np.ndarray]) -> None:
    folder, _ = hand_eye_folder
    poses = tmp_path / "poses.csv"
    lines = (folder / "poses.csv").read_text().splitlines()
    poses.write_text("\n".join(lines[:-1]) + "\n")  # the last image has no pose
    base = ["hand-eye", "--images", str(folder), "--board", "9x6", "--square-mm", "25", "-o", str(tmp_path / "X.yaml")]
    code, _, err = run(CalibrateCommand, base + ["--poses", str(poses)])
    assert code == 2 and "no pose for image(s) view11.png" in err
    code, _, err = run(CalibrateCommand, base + ["--poses", str(folder / "poses.csv"), "--method", "magic"])
    assert code == 2 and "--method: expected one of tsai" in err
    code, _, err = run(CalibrateCommand, base + ["--poses", str(tmp_path / "none.csv")])
    assert code == 2 and "robot poses file not found" in err


def test_hand_eye_source_is_pluggable(tmp_path: Path) -> None:
    board, camera = Chessboard((9, 6), 25.0), CameraIntrinsics.pinhole(600.0)
    scene = synthetic_hand_eye_scene(board, camera, poses=10, seed=8)

    class FromScene(CalibrateCommand):
        """What a --sim subclass does: views from elsewhere, same calibration and output."""

        def configure_hand_eye(self, parser: argparse.ArgumentParser) -> None:
            super().configure_hand_eye(parser)
            parser.add_argument("--sim", action="store_true")

        def collect(self, args: argparse.Namespace) -> CollectedViews:
            assert args.sim
            images = [render_board_view(board, invert_transform(f @ scene.camera2flange) @ scene.board2base, camera, seed=i)
                      for i, f in enumerate(scene.flange2base_true)]
            return CollectedViews(images, list(scene.flange2base), [f"sim{i}" for i in range(len(images))])

    output = tmp_path / "X.yaml"
    code, out, err = run(FromScene, ["hand-eye", "--sim", "--board", "9x6", "--square-mm", "25", "--method", "park", "-o", str(output)])
    assert code == 0, err
    assert pose_error(load_hand_eye(output), scene.camera2flange)[0] < 1e-3


def test_train_contact(tmp_path: Path) -> None:
    data = tmp_path / "contact.csv"
    save_contact_csv(data, *synthetic_contact_samples(150, seed=3))
    output = tmp_path / "contact.skops"
    code, out, err = run(TrainContactCommand, ["--csv", str(data), "-o", str(output)])
    assert code == 0, err
    assert "5-fold stratified CV accuracy" in out and "confusion" in out
    model = load_contact_model(output)
    assert model.sigma == 1.0
    (tmp_path / "bad.csv").write_text("Fx,Fy,Fz,Mx,My,Mz,label\n1,2,3,4,5,6,7\n")
    code, _, err = run(TrainContactCommand, ["--csv", str(tmp_path / "bad.csv"), "-o", str(output)])
    assert code == 2 and "bad.csv:2: column 'label'" in err
    code, _, err = run(TrainContactCommand, ["--csv", str(data), "-o", str(tmp_path / "model.pkl")])
    assert code == 2 and "must end in .skops" in err
