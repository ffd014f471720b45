"""Calibration files: plain YAML with units and frame names in the keys.

Intrinsics (``kind: camera_intrinsics``)::

    kind: camera_intrinsics
    image_size_px: [640, 480]          # width, height
    camera_matrix_px:                  # K, row-major, pixels
    - [536.07, 0.0, 342.37]
    - [0.0, 536.02, 235.54]
    - [0.0, 0.0, 1.0]
    dist_coeffs: [-0.265, -0.0467, 0.00183, -0.000315, 0.252]   # k1 k2 p1 p2 k3 (OpenCV order)
    rms_px: 0.409                      # optional: RMS reprojection error of the calibration
    board: {inner_corners: [9, 6], square_mm: 25.0}   # optional provenance
    views_used: 13                     # optional

Hand-eye (``kind: hand_eye``)::

    kind: hand_eye
    camera2flange:                     # 4x4 row-major, metres: camera optical frame -> flange
    - [-0.9946, -0.0604, -0.0839, 0.04486]
    - ...
    translation_m: [0.04486, 0.09152, 0.16993]     # the same, for humans (must agree)
    rotvec_rad: [..., ..., ...]                     # rotation vector of the 3x3 block (must agree)
    method: tsai
    board_spread: {translation_rms_mm: 0.4, rotation_rms_deg: 0.05}   # optional
    methods: {...}                     # optional: every method's result when run with 'all'
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from perception.boundedio import short
from perception.calibration.chessboard import Chessboard
from perception.calibration.handeye import HandEyeResult
from perception.camera import CameraIntrinsics
from perception.errors import InvalidInput
from perception.geometry import as_transform, matrix_from_rotvec_translation, rotvec_translation_from_matrix
from perception.limits import MAX_IMAGE_SIDE_PX
from perception.yamlio import YamlDocument, dump_yaml, to_plain

FloatArray = NDArray[np.float64]


def save_intrinsics(path: str | Path, intrinsics: CameraIntrinsics, board: Chessboard | None = None,
                    views_used: int | None = None) -> None:
    """Write an intrinsics file (see the module docstring)."""
    data: dict[str, Any] = {
        "kind": "camera_intrinsics",
        "image_size_px": list(intrinsics.image_size_px),
        "camera_matrix_px": to_plain(intrinsics.camera_matrix_px),
        "dist_coeffs": to_plain(intrinsics.dist_coeffs),
    }
    if intrinsics.rms_px is not None:
        data["rms_px"] = to_plain(intrinsics.rms_px, 6)
    if board is not None:
        data["board"] = {"inner_corners": list(board.inner_corners), "square_mm": board.square_mm}
    if views_used is not None:
        data["views_used"] = int(views_used)
    dump_yaml(path, data, "chargehand camera intrinsics: OpenCV pinhole model, pixels; dist_coeffs k1 k2 p1 p2 k3")


def load_intrinsics(path: str | Path) -> CameraIntrinsics:
    """Read and validate an intrinsics file.

    Raises:
        FileFormatError: naming the file, the field and its line.
    """
    doc = YamlDocument(path, kind="camera_intrinsics")
    doc.check_keys(["image_size_px", "camera_matrix_px", "dist_coeffs"], ["rms_px", "board", "views_used"])
    size = doc.array("image_size_px", shape=(2,))
    if np.any(size <= 0) or np.any(size != np.round(size)) or np.any(size > MAX_IMAGE_SIDE_PX):
        raise doc.error("image_size_px", f"expected two integers [width, height] in 1..{MAX_IMAGE_SIDE_PX}, "
                                         f"got {short(doc.data['image_size_px'])}")
    matrix = doc.array("camera_matrix_px", shape=(3, 3))
    dist = doc.array("dist_coeffs", sizes=(4, 5, 8, 12, 14))
    rms = doc.number("rms_px", minimum=0.0, optional=True)
    try:
        return CameraIntrinsics(matrix, dist, (int(size[0]), int(size[1])), rms)
    except InvalidInput as error:
        field = str(error).split(":", 1)[0]
        raise doc.error(field if field in doc.data else "camera_matrix_px", str(error).split(": ", 1)[-1]) from error


def _pose_entry(pose: FloatArray) -> dict[str, Any]:
    rotvec, translation = rotvec_translation_from_matrix(pose)
    return {"camera2flange": to_plain(pose), "translation_m": to_plain(translation), "rotvec_rad": to_plain(rotvec)}


def save_hand_eye(path: str | Path, chosen: HandEyeResult, all_results: dict[str, HandEyeResult] | None = None,
                  comment: str = "") -> None:
    """Write a hand-eye file with the chosen result (and every method's when given);
    ``comment`` (e.g. how the file was made) is added to the header comment."""
    data: dict[str, Any] = {"kind": "hand_eye", **_pose_entry(chosen.camera2flange), "method": chosen.method,
                            "board_spread": _spread_entry(chosen)}
    if all_results:
        data["methods"] = {name: {**_pose_entry(result.camera2flange), "board_spread": _spread_entry(result)}
                           for name, result in all_results.items()}
    header = ("chargehand eye-in-hand calibration: camera2flange takes camera-frame points (OpenCV\n"
              "optical frame) to flange (tool0) coordinates; metres, radians")
    dump_yaml(path, data, header + (f"\n{comment}" if comment else ""))


def _spread_entry(result: HandEyeResult) -> dict[str, float]:
    spread = result.spread
    return {"translation_rms_mm": to_plain(spread.translation_rms_mm, 6),
            "rotation_rms_deg": to_plain(spread.rotation_rms_deg, 6),
            "translation_max_mm": to_plain(spread.translation_max_mm, 6),
            "rotation_max_deg": to_plain(spread.rotation_max_deg, 6)}


def load_hand_eye(path: str | Path) -> FloatArray:
    """Read and validate a hand-eye file; returns ``camera2flange`` (4x4, metres).

    ``translation_m`` and ``rotvec_rad``, when present, must agree with the matrix (1e-6).

    Raises:
        FileFormatError: naming the file, the field and its line.
    """
    doc = YamlDocument(path, kind="hand_eye")
    doc.check_keys(["camera2flange"], ["translation_m", "rotvec_rad", "method", "board_spread", "methods"])
    matrix = doc.array("camera2flange", shape=(4, 4))
    try:
        pose = as_transform(matrix, "camera2flange", tol=1e-6)
    except InvalidInput as error:
        raise doc.error("camera2flange", str(error).split(": ", 1)[-1]) from error
    rotvec, translation = rotvec_translation_from_matrix(pose)
    if "translation_m" in doc.data:
        given = doc.array("translation_m", shape=(3,))
        if np.abs(given - translation).max() > 1e-6:
            raise doc.error("translation_m", f"{given.tolist()} disagrees with the last column of camera2flange "
                                             f"{translation.tolist()}")
    if "rotvec_rad" in doc.data:
        given = doc.array("rotvec_rad", shape=(3,))
        if np.abs(matrix_from_rotvec_translation(given, translation)[:3, :3] - pose[:3, :3]).max() > 1e-6:
            raise doc.error("rotvec_rad", f"{given.tolist()} disagrees with the rotation of camera2flange "
                                          f"(rotvec {rotvec.tolist()})")
    return pose
