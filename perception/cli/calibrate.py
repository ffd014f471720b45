"""``chargehand calibrate camera|hand-eye``: intrinsics and eye-in-hand calibration from images.

The image (and robot pose) source is :meth:`CalibrateCommand.collect`; a subclass can override
it (and add options in :meth:`configure_hand_eye` / :meth:`configure_camera`, and a board in
:meth:`default_board`) to take views from the simulated robot instead of a folder and a poses
file. A source may also report the camera's intrinsics and, in simulation, the true mount
(:class:`CollectedViews`); the error against it is then printed per method.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from perception.calibration.chessboard import Chessboard
from perception.calibration.eye_in_hand import calibrate_eye_in_hand
from perception.calibration.files import load_intrinsics, save_hand_eye, save_intrinsics
from perception.calibration.handeye import HAND_EYE_METHODS
from perception.calibration.intrinsics import calibrate_camera
from perception.calibration.poses import load_robot_poses
from perception.camera import CameraIntrinsics
from perception.cli.common import EXIT_OK, PerceptionCommand, check_output_path
from perception.errors import FileFormatError, InvalidInput
from perception.geometry import pose_error, rotvec_translation_from_matrix
from perception.images import list_images, load_images

FloatArray = NDArray[np.float64]


class CollectedViews(NamedTuple):
    """Calibration input: images, the flange pose per image (None for intrinsics), their names.

    Optional, from sources that know them: ``intrinsics`` the camera reports (used for
    hand-eye when ``--intrinsics`` is not given; None: estimate from the images),
    ``camera2flange_true`` (4x4, m: simulation only; the error is printed), and ``source``
    (one line describing where the views came from)."""

    images: list[NDArray[np.uint8]]
    flange2base: list[FloatArray] | None
    names: list[str]
    intrinsics: CameraIntrinsics | None = None
    camera2flange_true: FloatArray | None = None
    source: str = ""


class CalibrateCommand(PerceptionCommand):
    """Camera intrinsics or eye-in-hand (camera2flange) calibration from chessboard views."""

    name = "calibrate"
    help = "calibrate the wrist camera: intrinsics (camera) or camera2flange (hand-eye)"
    description = (
        "camera: intrinsics (K, 5 distortion terms) from chessboard images, RMS reprojection error.\n"
        "hand-eye: camera2flange (AX = XB, cv2.calibrateHandEye) from chessboard images taken at\n"
        "known flange poses (one per image; CSV x,y,z,rx,ry,rz or YAML, see docs/perception.md),\n"
        "with the spread of the implied board pose in the base frame as a check.\n\n"
        "examples:\n"
        "  chargehand calibrate camera --images calib/ --board 9x6 --square-mm 25 -o K.yaml\n"
        "  chargehand calibrate hand-eye --images calib/ --poses calib/poses.csv --board 9x6 \\\n"
        "      --square-mm 25 --intrinsics K.yaml --method all -o camera2flange.yaml\n"
        "  chargehand calibrate hand-eye --images calib/ --poses calib/poses.csv --board 9x6 \\\n"
        "      --square-mm 25 --intrinsics K.yaml --method all --choose tsai -o camera2flange.yaml\n\n"
        "exit codes: 0 calibrated, 1 calibration failed, 2 invalid input (files, board size)"
    )

    def configure(self, parser: argparse.ArgumentParser) -> None:
        sub = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
        camera = sub.add_parser("camera", help="intrinsics from chessboard images",
                                description="Intrinsics from chessboard images (see 'calibrate --help').")
        self.configure_camera(camera)
        hand_eye = sub.add_parser("hand-eye", help="camera2flange from chessboard images and robot poses",
                                  description="Eye-in-hand calibration (see 'calibrate --help').")
        self.configure_hand_eye(hand_eye)

    def _board_options(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--images", type=Path, help="folder of chessboard images (png, jpg, ...)")
        parser.add_argument("--board", help="inner corners COLUMNSxROWS, e.g. 9x6 (required)")
        parser.add_argument("--square-mm", type=float, help="square side, mm (required)")
        parser.add_argument("-o", "--output", type=Path, required=True, help="YAML file to write")

    def configure_camera(self, parser: argparse.ArgumentParser) -> None:
        """Options of ``calibrate camera`` (a subclass may add its own)."""
        self._board_options(parser)

    def configure_hand_eye(self, parser: argparse.ArgumentParser) -> None:
        """Options of ``calibrate hand-eye`` (a subclass may add e.g. ``--sim``)."""
        self._board_options(parser)
        parser.add_argument("--poses", type=Path, help="flange2base per image: .csv (x,y,z m, rx,ry,rz rad) or .yaml")
        parser.add_argument("--intrinsics", type=Path, default=None,
                            help="intrinsics YAML (default: estimate from the images)")
        parser.add_argument("--method", default="tsai",
                            help=f"{' | '.join(HAND_EYE_METHODS)} | all "
                                 "(default tsai, the paper's; all: run every method)")
        parser.add_argument("--choose", default="spread",
                            help="with --method all, the result written as camera2flange: a method name, or spread "
                                 "(the smallest board spread; default)")

    def default_board(self, args: argparse.Namespace) -> Chessboard | None:
        """The board when ``--board``/``--square-mm`` are not given (None: they are required).
        A source that knows its board (the simulated cell) returns it."""
        return None

    def board(self, args: argparse.Namespace) -> Chessboard:
        """The chessboard from ``--board`` and ``--square-mm``, or :meth:`default_board`."""
        if args.board is None and args.square_mm is None:
            board = self.default_board(args)
            if board is not None:
                return board
        if args.board is None or args.square_mm is None:
            raise InvalidInput("--board and --square-mm are required "
                               "(inner corners COLUMNSxROWS and the square side in mm)")
        return Chessboard.parse(args.board, args.square_mm)

    def hand_eye_comment(self, args: argparse.Namespace, views: CollectedViews) -> str:
        """Lines added to the hand-eye file's header comment: where the views came from."""
        return views.source

    def collect(self, args: argparse.Namespace) -> CollectedViews:
        """Images (and, for hand-eye, ``flange2base`` per image) from ``--images`` / ``--poses``.

        Override to take views from elsewhere (e.g. the simulated cell).

        Raises:
            FileFormatError: missing folder, unreadable image, poses file problems, an image
                without a pose or a pose without an image.
        """
        if args.images is None:
            raise InvalidInput("--images is required")
        files = list_images(args.images)
        images = load_images(files)
        names = [file.name for file in files]
        if args.target != "hand-eye":
            return CollectedViews(images, None, names)
        if args.poses is None:
            raise InvalidInput("--poses is required for hand-eye calibration")
        poses = load_robot_poses(args.poses)
        missing = [name for name in names if name not in poses]
        if missing:
            raise FileFormatError(f"{args.poses}: no pose for image(s) {', '.join(missing)} in {args.images}")
        extra = [name for name in poses if name not in names]
        if extra:
            raise FileFormatError(f"{args.poses}: pose(s) for {', '.join(extra)} but no such image in {args.images}")
        return CollectedViews(images, [poses[name] for name in names], names)

    def execute(self, args: argparse.Namespace) -> int:
        check_output_path(args.output, "-o")
        board = self.board(args)
        if args.target == "camera":
            return self._camera(args, board)
        return self._hand_eye(args, board)

    def _camera(self, args: argparse.Namespace, board: Chessboard) -> int:
        views = self.collect(args)
        result = calibrate_camera(views.images, board, views.names)
        save_intrinsics(args.output, result.intrinsics, board, len(result.used))
        k = result.intrinsics.camera_matrix_px
        columns, rows = board.inner_corners
        print(f"camera calibrated from {len(result.used)} of {len(views.images)} images "
              f"({columns}x{rows} board, {board.square_mm:g} mm squares)", file=self.out)
        print(f"  RMS reprojection error: {result.intrinsics.rms_px:.4f} px", file=self.out)
        print(f"  fx {k[0, 0]:.3f}  fy {k[1, 1]:.3f}  cx {k[0, 2]:.3f}  cy {k[1, 2]:.3f} px", file=self.out)
        dist = " ".join(f"{v:.5f}" for v in result.intrinsics.dist_coeffs)
        print(f"  dist_coeffs (k1 k2 p1 p2 k3): {dist}", file=self.out)
        for reason in result.reasons:
            print(f"  skipped {reason}", file=self.out)
        print(f"  written {args.output}", file=self.out)
        return EXIT_OK

    def _hand_eye(self, args: argparse.Namespace, board: Chessboard) -> int:
        method = str(args.method).lower()
        if method != "all" and method not in HAND_EYE_METHODS:
            raise InvalidInput(f"--method: expected one of {', '.join(HAND_EYE_METHODS)} or all, got {args.method!r}")
        choose = str(args.choose).lower()
        if choose != "spread" and choose not in HAND_EYE_METHODS:
            raise InvalidInput(f"--choose: expected spread or one of {', '.join(HAND_EYE_METHODS)}, "
                               f"got {args.choose!r}")
        if choose != "spread" and method not in ("all", choose):
            raise InvalidInput(f"--choose {choose}: that method is not run with --method {method} (use --method all)")
        intrinsics = load_intrinsics(args.intrinsics) if args.intrinsics is not None else None
        views = self.collect(args)
        assert views.flange2base is not None
        if intrinsics is None:
            intrinsics = views.intrinsics
        result = calibrate_eye_in_hand(views.images, views.names, views.flange2base, board, intrinsics, method)
        chosen = result.results[choose] if choose != "spread" else result.chosen
        save_hand_eye(args.output, chosen, result.results if len(result.results) > 1 else None,
                      self.hand_eye_comment(args, views))
        if result.intrinsics_estimated:
            source = "estimated from the same images"
        else:
            source = f"from {args.intrinsics}" if args.intrinsics is not None else "reported by the camera"
        if views.source:
            print(views.source, file=self.out)
        rms = f", RMS {result.intrinsics.rms_px:.3f} px" if result.intrinsics.rms_px is not None else ""
        print(f"hand-eye calibrated from {len(result.used)} of {len(views.images)} views (intrinsics {source}{rms})",
              file=self.out)
        truth = views.camera2flange_true
        print("  method       translation_m (x, y, z)              rotvec_rad (x, y, z)           "
              "board spread: mm RMS/max, deg RMS/max" + ("   error vs true mount" if truth is not None else ""),
              file=self.out)
        for name, entry in result.results.items():
            rotvec, translation = rotvec_translation_from_matrix(entry.camera2flange)
            spread = entry.spread
            marker = "*" if entry is chosen else " "
            line = (f" {marker}{name:11s} ({translation[0]: .5f}, {translation[1]: .5f}, {translation[2]: .5f})   "
                    f"({rotvec[0]: .4f}, {rotvec[1]: .4f}, {rotvec[2]: .4f})   "
                    f"{spread.translation_rms_mm:.3f}/{spread.translation_max_mm:.3f}  "
                    f"{spread.rotation_rms_deg:.4f}/{spread.rotation_max_deg:.4f}")
            if truth is not None:
                error_m, error_deg = pose_error(entry.camera2flange, truth)
                line += f"   {error_m * 1000:.3f} mm  {error_deg:.4f} deg"
            print(line, file=self.out)
        for reason in result.reasons:
            print(f"  skipped {reason}", file=self.out)
        why = ""
        if len(result.results) > 1:
            why = ": the smallest board spread" if choose == "spread" else ", by --choose"
        print(f"  written {args.output} (method {chosen.method}{why})", file=self.out)
        return EXIT_OK
