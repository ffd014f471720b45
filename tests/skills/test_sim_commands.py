"""``chargehand calibrate hand-eye --sim`` and ``chargehand train-contact --sim``, end to end on
the simulated cell: driven as the executive's CLI drives them (configure, parse, run)."""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from hardware.sim import CellConfig, make_scenario
from perception.calibration import load_hand_eye
from perception.contact import load_contact_model
from perception.contact.training import load_contact_csv
from perception.geometry import pose_error
from skills.commands import CalibrateSimCommand, TrainContactSimCommand

pytestmark = pytest.mark.sim


def run(command: type, argv: list[str]) -> tuple[int, str, str]:
    """Configure a fresh parser, parse ``argv``, run; returns (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    instance = command(stdout=out, stderr=err)
    parser = argparse.ArgumentParser(prog=f"chargehand {instance.name}")
    instance.configure(parser)
    code = instance.run(parser.parse_args(argv))
    return code, out.getvalue(), err.getvalue()


def true_mount(seed: int) -> np.ndarray:
    """The cell's true camera2flange for ``seed`` (what ``cell.truth().camera2flange`` reports)."""
    return make_scenario(CellConfig(), seed).camera2flange


@pytest.fixture(scope="module")
def hand_eye_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, str, str, Path]:
    output = tmp_path_factory.mktemp("handeye") / "camera2flange.yaml"
    code, out, err = run(CalibrateSimCommand, ["hand-eye", "--sim", "--poses", "20", "--seed", "1", "--method", "all",
                                               "--choose", "tsai", "-o", str(output)])
    return code, out, err, output


@pytest.mark.parametrize("method", ["tsai", "park", "horaud", "daniilidis"])
def test_hand_eye_sim_meets_the_targets(hand_eye_run: tuple[int, str, str, Path], method: str) -> None:
    code, out, err, output = hand_eye_run
    assert code == 0, err
    entry = yaml.safe_load(output.read_text())["methods"][method]
    error_m, error_deg = pose_error(np.array(entry["camera2flange"]), true_mount(1))
    assert error_deg <= 0.1 and error_m <= 0.5e-3, f"{method}: {error_deg:.3f} deg, {error_m * 1000:.3f} mm"


def test_hand_eye_sim_prints_every_method_and_writes_a_mission_file(hand_eye_run: tuple[int, str, str, Path]) -> None:
    code, out, err, output = hand_eye_run
    assert code == 0, err
    assert "simulated cell, seed 1: 20 views" in out and "error vs true mount" in out
    assert "hand-eye calibrated from 20 of 20 views (intrinsics reported by the camera)" in out
    rows = {line.split()[0].lstrip("*"): line for line in out.splitlines() if line.startswith((" *", "  ")) and "(" in line}
    assert set(rows) >= {"tsai", "park", "horaud", "daniilidis", "andreff"}
    assert rows["tsai"].startswith(" *") and " mm " in rows["tsai"] and rows["tsai"].rstrip().endswith("deg")
    data = yaml.safe_load(output.read_text())
    assert data["method"] == "tsai"
    np.testing.assert_allclose(load_hand_eye(output), np.array(data["methods"]["tsai"]["camera2flange"]), atol=1e-12)
    assert data["board_spread"]["translation_rms_mm"] < 0.5  # the check a real robot has


def test_hand_eye_sim_with_estimated_intrinsics(tmp_path: Path) -> None:
    output = tmp_path / "X.yaml"
    code, out, err = run(CalibrateSimCommand, ["hand-eye", "--sim", "--poses", "12", "--seed", "2",
                                               "--estimate-intrinsics", "-o", str(output)])
    assert code == 0, err
    assert "intrinsics estimated from the same images" in out
    error_m, error_deg = pose_error(load_hand_eye(output), true_mount(2))
    assert error_deg < 0.3 and error_m < 1.5e-3  # loose: 12 views, and K from the same images


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--poses", "2"], "--poses: expected 5-100 views"),
        (["--poses", "many"], "--poses: with --sim, expected the number of views"),
        (["--method", "magic"], "--method: expected one of tsai"),
        (["--method", "park", "--choose", "tsai"], "--choose tsai: that method is not run with --method park"),
        (["--images", "somewhere"], "--images and --sim exclude each other"),
        (["--board", "9x6", "--square-mm", "25"], "the simulated cell's board has 8x6 inner corners of 15 mm"),
        (["-o", "no/such/folder/X.yaml"], "cannot write there: folder no/such/folder does not exist"),
    ],
)
def test_hand_eye_sim_invalid_input_is_exit_2(tmp_path: Path, argv: list[str], message: str) -> None:
    base = {"-o": str(tmp_path / "X.yaml")}
    options = ["hand-eye", "--sim"] + (argv if "-o" in argv else argv + ["-o", base["-o"]])
    code, out, err = run(CalibrateSimCommand, options)
    assert code == 2, err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "X.yaml").exists()


def test_train_contact_sim_small(tmp_path: Path) -> None:
    model, samples = tmp_path / "contact.skops", tmp_path / "samples.csv"
    code, out, err = run(TrainContactSimCommand, ["--sim", "--samples", "60", "--seed", "3", "--save-csv", str(samples),
                                                  "-o", str(model)])
    assert code == 0, err
    assert "simulated cell, seed 3: 60 in-contact samples from" in out
    assert "RBF SVM: sigma 1, C 10" in out
    assert "5-fold stratified CV accuracy (folds keep each episode whole): " in out
    assert "confusion (rows true 0/1, columns predicted 0/1): [[" in out
    classifier = load_contact_model(model)
    assert classifier.sigma == 1.0 and classifier.C == 10.0
    wrenches, labels = load_contact_csv(samples)
    assert wrenches.shape == (60, 6) and set(labels.tolist()) == {0, 1}
    assert set(np.unique(classifier.predict(wrenches)).tolist()) <= {0, 1}
    # the saved samples train the same model through --csv (C given: the CSV default is 1)
    code, out_csv, err = run(TrainContactSimCommand, ["--csv", str(samples), "--C", "10", "-o", str(tmp_path / "again.skops")])
    assert code == 0, err
    cv_line = next(line for line in out.splitlines() if "CV accuracy" in line)
    assert cv_line.split(" (")[0] in out_csv


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--sim", "--samples", "5"], "--samples: expected 20-20000, got 5"),
        (["--sim", "--csv", "data.csv"], "--csv and --sim exclude each other"),
        (["--sim", "--save-csv", "no/such/folder/s.csv"], "--save-csv no/such/folder/s.csv: cannot write there"),
        (["--sim", "-o", "no/such/folder/m.skops"], "-o no/such/folder/m.skops: cannot write there"),
        (["--sim", "--C", "0"], "--sigma and --C must be positive"),
        (["--save-csv", "s.csv", "--csv", "data.csv"], "--save-csv is for --sim"),
    ],
)
def test_train_contact_sim_invalid_input_is_exit_2(tmp_path: Path, argv: list[str], message: str) -> None:
    argv = argv if "-o" in argv else argv + ["-o", str(tmp_path / "m.skops")]
    code, out, err = run(TrainContactSimCommand, argv)
    assert code == 2, err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_the_chargehand_entry_points_are_these_commands(tmp_path: Path) -> None:
    script = Path(sys.executable).with_name("chargehand")
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    result = subprocess.run([str(script), "calibrate", "hand-eye", "--sim", "--poses", "2", "-o", str(tmp_path / "X.yaml")],
                            capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode == 2
    assert result.stderr.startswith("chargehand calibrate: invalid input: --poses") and result.stderr.count("\n") == 1
    result = subprocess.run([str(script), "train-contact", "--help"], capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode == 0 and "--sim" in result.stdout and "--save-csv" in result.stdout


def test_the_mission_hand_eye_file_is_what_its_header_command_writes(tmp_path: Path) -> None:
    shipped = Path(__file__).resolve().parents[2] / "missions" / "assets" / "sim_camera2flange.yaml"
    header = [line for line in shipped.read_text().splitlines() if line.startswith("# regenerate with: ")]
    assert len(header) == 1
    argv = header[0].removeprefix("# regenerate with: chargehand calibrate ").split()
    assert argv[:2] == ["hand-eye", "--sim"] and argv[-2] == "-o"
    code, out, err = run(CalibrateSimCommand, argv[:-1] + [str(tmp_path / "again.yaml")])
    assert code == 0, err
    np.testing.assert_allclose(load_hand_eye(tmp_path / "again.yaml"), load_hand_eye(shipped), atol=1e-6)
    error_m, error_deg = pose_error(load_hand_eye(shipped), true_mount(0))
    assert error_deg <= 0.1 and error_m <= 0.5e-3
