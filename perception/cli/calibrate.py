"""``chargehand calibrate camera|hand-eye``: intrinsics and eye-in-hand calibration from images.

The image (and robot pose) source is :meth:`CalibrateCommand.collect`; a subclass can override
it (and add options in :meth:`configure_hand_eye` / :meth:`configure_camera`) to take views
from the simulated robot instead of a folder and a poses file.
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
from perception.cli.common import EXIT_OK, PerceptionCommand
from perception.errors import FileFormatError, InvalidInput
from perception.geometry import rotvec_translation_from_matrix
from perception.images import list_images, load_image

FloatArray = NDArray[np.float64]


class CollectedViews(NamedTuple):
    """Calibration input: images, the flange pose per image (None for intrinsics), their names."""

    images: list[NDArray[np.uint8]]
    flange2base: list[FloatArray] | None
    names: list[str]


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
        "      --square-mm 25 --intrinsics K.yaml --method all -o camera2flange.yaml\n\n"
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
        parser.add_argument("--board", required=True, help="inner corners COLUMNSxROWS, e.g. 9x6")
        parser.add_argument("--square-mm", type=float, required=True, help="square side, mm")
        parser.add_argument("-o", "--output", type=Path, required=True, help="YAML file to write")

    def configure_camera(self, parser: argparse.ArgumentParser) -> None:
        """Options of ``calibrate camera`` (a subclass may add its own)."""
        self._board_options(parser)

    def configure_hand_eye(self, parser: argparse.ArgumentParser) -> None:
        """Options of ``calibrate hand-eye`` (a subclass may add e.g. ``--sim``)."""
        self._board_options(parser)
        parser.add_argument("--poses", type=Path, help="flange2base per image: .csv (x,y,z m, rx,ry,rz rad) or .yaml")
        parser.add_argument("--intrinsics", type=Path, default=None, help="intrinsics YAML (default: estimate from the images)")
        parser.add_argument("--method", default="all", help=f"{' | '.join(HAND_EYE_METHODS)} | all (default all: keep the smallest spread)")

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
        images = [load_image(file) for file in files]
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
        board = Chessboard.parse(args.board, args.square_mm)
        if args.target == "camera":
            return self._camera(args, board)
        return self._hand_eye(args, board)

    def _camera(self, args: argparse.Namespace, board: Chessboard) -> int:
        views = self.collect(args)
        result = calibrate_camera(views.images, board, views.names)
        save_intrinsics(args.output, result.intrinsics, board, len(result.used))
        k = result.intrinsics.camera_matrix_px
        print(f"camera calibrated from {len(result.used)} of {len(views.images)} images "
              f"({board.inner_corners[0]}x{board.inner_corners[1]} board, {board.square_mm:g} mm squares)", file=self.out)
        print(f"  RMS reprojection error: {result.intrinsics.rms_px:.4f} px", file=self.out)
        print(f"  fx {k[0, 0]:.3f}  fy {k[1, 1]:.3f}  cx {k[0, 2]:.3f}  cy {k[1, 2]:.3f} px", file=self.out)
        print(f"  dist_coeffs (k1 k2 p1 p2 k3): {' '.join(f'{v:.5f}' for v in result.intrinsics.dist_coeffs)}", file=self.out)
        for reason in result.reasons:
            print(f"  skipped {reason}", file=self.out)
        print(f"  written {args.output}", file=self.out)
        return EXIT_OK

    def _hand_eye(self, args: argparse.Namespace, board: Chessboard) -> int:
        method = str(args.method).lower()
        if method != "all" and method not in HAND_EYE_METHODS:
            raise InvalidInput(f"--method: expected one of {', '.join(HAND_EYE_METHODS)} or all, got {args.method!r}")
        intrinsics = load_intrinsics(args.intrinsics) if args.intrinsics is not None else None
        views = self.collect(args)
        assert views.flange2base is not None
        result = calibrate_eye_in_hand(views.images, views.names, views.flange2base, board, intrinsics, method)
        save_hand_eye(args.output, result.chosen, result.results if len(result.results) > 1 else None)
        source = "estimated from the same images" if result.intrinsics_estimated else f"from {args.intrinsics}"
        print(f"hand-eye calibrated from {len(result.used)} of {len(views.images)} views (intrinsics {source}"
              + (f", RMS {result.intrinsics.rms_px:.3f} px" if result.intrinsics.rms_px is not None else "") + ")", file=self.out)
        print("  method       translation_m (x, y, z)              rotvec_rad (x, y, z)           "
              "board spread: mm RMS/max, deg RMS/max", file=self.out)
        for name, entry in result.results.items():
            rotvec, translation = rotvec_translation_from_matrix(entry.camera2flange)
            spread = entry.spread
            marker = "*" if entry is result.chosen else " "
            print(f" {marker}{name:11s} ({translation[0]: .5f}, {translation[1]: .5f}, {translation[2]: .5f})   "
                  f"({rotvec[0]: .4f}, {rotvec[1]: .4f}, {rotvec[2]: .4f})   "
                  f"{spread.translation_rms_mm:.3f}/{spread.translation_max_mm:.3f}  "
                  f"{spread.rotation_rms_deg:.4f}/{spread.rotation_max_deg:.4f}", file=self.out)
        for reason in result.reasons:
            print(f"  skipped {reason}", file=self.out)
        print(f"  written {args.output} (method {result.chosen.method})", file=self.out)
        return EXIT_OK
