"""``chargehand calibrate`` and ``chargehand train-contact`` with the simulated cell as a data source.

Perception's commands take images, robot poses and wrenches from files; these subclasses add
``--sim``, which drives the PyBullet cell instead (:func:`skills.tools.handeye_sim.collect_sim_views`,
:func:`skills.tools.contact_data.collect_contact_data`). Everything else (calibration, training,
reports, output files, exit codes) is perception's. They live in ``skills`` because they need
both the cell (``hardware``) and ``perception``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import cast

import numpy as np
from numpy.typing import NDArray

from hardware.errors import HardwareError
from perception.calibration.chessboard import Chessboard
from perception.camera import CameraIntrinsics
from perception.cli import CalibrateCommand, CollectedViews, TrainContactCommand
from perception.cli.common import check_output_path
from perception.errors import InvalidInput, PerceptionError

MIN_SIM_VIEWS = 5  #: calibrate_eye_in_hand's minimum
MAX_SIM_VIEWS = 100
MIN_SIM_SAMPLES = 20
MAX_SIM_SAMPLES = 20000
SIM_PENALTY = 10.0  #: C for --sim data (see TrainContactSimCommand)


class SimulationFailed(PerceptionError):
    """The simulated cell could not produce the data (a view out of reach, a stop)."""


class CalibrateSimCommand(CalibrateCommand):
    """``calibrate`` with ``hand-eye --sim``: views of the cell's chessboard from the simulated arm."""

    description = CalibrateCommand.description.replace(
        "\n\nexit codes:",
        "\n  chargehand calibrate hand-eye --sim --poses 20 --seed 0 -o camera2flange.yaml\n"
        "  chargehand calibrate hand-eye --sim --poses 20 --seed 0 --method all --choose tsai \\\n"
        "      -o missions/assets/sim_camera2flange.yaml\n\n"
        "hand-eye --sim: drive the simulated UR5 to --poses views of the cell's chessboard (8x6 inner\n"
        "corners, 15 mm) and calibrate from them, with the camera's own intrinsics unless\n"
        "--estimate-intrinsics; the error against the cell's true mount is printed too.\n\n"
        "exit codes:").replace("1 calibration failed", "1 calibration or simulation failed")

    def configure_hand_eye(self, parser: argparse.ArgumentParser) -> None:
        super().configure_hand_eye(parser)
        parser.add_argument("--sim", action="store_true",
                            help="take views from the simulated cell; --poses is then the number of views (default 20)")
        parser.add_argument("--seed", type=int, default=0,
                            help="with --sim: seed of the cell and of the view poses, default 0")
        parser.add_argument("--estimate-intrinsics", action="store_true",
                            help="with --sim: estimate the intrinsics from the same images instead of using "
                                 "the camera's")

    def default_board(self, args: argparse.Namespace) -> Chessboard | None:
        if getattr(args, "sim", False):
            from hardware.sim.config import CellConfig  # the cell's modules load on use: `chargehand --help` stays fast

            board = CellConfig().chessboard
            cols, rows = board.inner_corners
            return Chessboard((cols, rows), board.square_m * 1000.0)
        return None

    def execute(self, args: argparse.Namespace) -> int:
        if getattr(args, "sim", False):
            self._check_sim_options(args)
        return super().execute(args)

    def _check_sim_options(self, args: argparse.Namespace) -> None:
        if args.images is not None:
            raise InvalidInput("--images and --sim exclude each other: --sim takes its images from the simulated cell")
        if args.intrinsics is not None and args.estimate_intrinsics:
            raise InvalidInput("--intrinsics and --estimate-intrinsics exclude each other")
        args.pose_count = _pose_count(args.poses)
        if args.board is not None or args.square_mm is not None:
            cell = self.default_board(args)
            given = self.board(argparse.Namespace(board=args.board, square_mm=args.square_mm))
            assert cell is not None
            if (given.inner_corners, given.square_mm) != (cell.inner_corners, cell.square_mm):
                raise InvalidInput(f"--board {args.board} --square-mm {args.square_mm}: the simulated cell's board has "
                                   f"{cell.inner_corners[0]}x{cell.inner_corners[1]} inner corners of "
                                   f"{cell.square_mm:g} mm "
                                   "(leave both out with --sim)")

    def hand_eye_comment(self, args: argparse.Namespace, views: CollectedViews) -> str:
        if not getattr(args, "sim", False):
            return super().hand_eye_comment(args, views)
        return f"{views.source}\nregenerate with: {sim_command_line(args)}"

    def collect(self, args: argparse.Namespace) -> CollectedViews:
        if not getattr(args, "sim", False):
            if getattr(args, "estimate_intrinsics", False):
                raise InvalidInput("--estimate-intrinsics is for --sim (without --intrinsics, real images are used "
                                   "to estimate them)")
            return super().collect(args)
        from skills.tools.handeye_sim import collect_sim_views

        start = time.perf_counter()
        try:
            views = collect_sim_views(args.pose_count, args.seed)
        except HardwareError as error:
            raise SimulationFailed(f"simulated calibration run (seed {args.seed}): {error}") from error
        print(f"drove the simulated arm to {len(views.images)} views in {time.perf_counter() - start:.1f} s wall"
              + (f" ({len(views.skipped)} candidate view(s) skipped: unsafe path or board not in clear view)"
                 if views.skipped else ""),
              file=self.out)
        camera = CameraIntrinsics(views.camera_matrix_px, views.dist_coeffs, views.image_size_px)
        source = (f"simulated cell, seed {args.seed}: {len(views.images)} views of the {views.board_inner_corners[0]}x"
                  f"{views.board_inner_corners[1]} board ({views.board_square_mm:g} mm)")
        return CollectedViews(views.images, views.flange2base, views.names,
                              None if args.estimate_intrinsics else camera, views.camera2flange_true, source)


def sim_command_line(args: argparse.Namespace) -> str:
    """The ``chargehand calibrate hand-eye --sim`` command that reproduces this run."""
    words = ["chargehand calibrate hand-eye --sim", f"--poses {args.pose_count}", f"--seed {args.seed}",
             f"--method {args.method}"]
    if str(args.method).lower() == "all":
        words.append(f"--choose {args.choose}")
    if args.estimate_intrinsics:
        words.append("--estimate-intrinsics")
    if args.intrinsics is not None:
        words.append(f"--intrinsics {args.intrinsics}")
    return " ".join([*words, f"-o {args.output}"])


def _pose_count(value: Path | None) -> int:
    """``--poses`` read as a number of simulated views."""
    if value is None:
        return 20
    try:
        count = int(str(value))
    except ValueError:
        raise InvalidInput(f"--poses: with --sim, expected the number of views ({MIN_SIM_VIEWS}-{MAX_SIM_VIEWS}), "
                           f"got {str(value)!r}") from None
    if not MIN_SIM_VIEWS <= count <= MAX_SIM_VIEWS:
        raise InvalidInput(f"--poses: expected {MIN_SIM_VIEWS}-{MAX_SIM_VIEWS} views (a hand-eye calibration needs "
                           f"at least {MIN_SIM_VIEWS}), got {count}")
    return count


class TrainContactSimCommand(TrainContactCommand):
    """``train-contact`` with ``--sim``: labelled wrenches from insertion episodes in the cell.

    ``C`` defaults to 10 for ``--sim`` data: with sigma = 1 (the paper's) on eq. (8) features,
    which lie in [0, 2], the RBF kernel is smooth over the whole feature range, and C = 1
    regularises the boundary too much (5-fold CV 0.915 on the 400-sample seed-0 set; 0.970
    with C = 10). Recorded CSV data keeps perception's default, C = 1.
    """

    description = TrainContactCommand.description.replace(
        "\n\nexit codes:",
        "\n  chargehand train-contact --sim --samples 400 --seed 0 -o contact.skops\n"
        "  chargehand train-contact --sim --samples 400 --seed 0 --save-csv sim_contact.csv \\\n"
        "      -o skills/data/contact_svm.skops\n\n"
        "--sim: run insertion episodes in the simulated cell (random lateral offset 0-3.5 mm, tilt\n"
        "0-0.5 deg) and label each in-contact F/T sample from the ground truth (1: within 1 mm of\n"
        "the socket axis and advancing); C defaults to 10 there (docs/perception.md says why).\n\n"
        "exit codes:").replace("0 trained, 2 invalid input", "0 trained, 1 simulation failed, 2 invalid input")
    help = "train the insertion-gate SVM from labelled wrenches (CSV or --sim) and save a .skops model"
    penalty_help = f"SVM penalty, default 1 (with --sim {SIM_PENALTY:g}: see docs/perception.md)"

    def configure_source(self, parser: argparse.ArgumentParser) -> None:
        super().configure_source(parser)
        parser.add_argument("--sim", action="store_true",
                            help="collect the samples in the simulated cell instead of --csv")
        parser.add_argument("--samples", type=int, default=400,
                            help="with --sim: in-contact samples to collect, default 400")
        parser.add_argument("--save-csv", type=Path, default=None,
                            help="with --sim: also write the collected samples (Fx,Fy,Fz,Mx,My,Mz,label) to this CSV")

    def default_penalty(self, args: argparse.Namespace) -> float:
        return SIM_PENALTY if args.sim else 1.0

    def collect(self, args: argparse.Namespace) -> tuple[NDArray[np.float64], ...]:
        if not args.sim:
            if args.save_csv is not None:
                raise InvalidInput("--save-csv is for --sim (the --csv data is already a file)")
            return super().collect(args)
        if args.csv is not None:
            raise InvalidInput("--csv and --sim exclude each other: give one data source")
        if not MIN_SIM_SAMPLES <= args.samples <= MAX_SIM_SAMPLES:
            raise InvalidInput(f"--samples: expected {MIN_SIM_SAMPLES}-{MAX_SIM_SAMPLES}, got {args.samples}")
        check_output_path(args.save_csv, "--save-csv")
        from skills.tools.contact_data import collect_contact_data

        start = time.perf_counter()
        try:
            data = collect_contact_data(args.samples, args.seed)
        except HardwareError as error:
            raise SimulationFailed(f"simulated insertions (seed {args.seed}): {error}") from error
        print(f"simulated cell, seed {args.seed}: {len(data.labels)} in-contact samples from {data.episodes} insertion "
              f"episodes in {time.perf_counter() - start:.1f} s wall", file=self.out)
        if args.save_csv is not None:
            from perception.contact.training import save_contact_csv

            save_contact_csv(args.save_csv, data.wrenches, data.labels)
            print(f"samples written to {args.save_csv}", file=self.out)
        # folds keep each insertion episode whole (labels and episode ids are integer arrays)
        return cast(tuple[NDArray[np.float64], ...], (data.wrenches, data.labels, data.episode_ids))


__all__ = ["CalibrateSimCommand", "SimulationFailed", "TrainContactSimCommand"]
