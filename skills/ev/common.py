"""Parameter types and helpers shared by the EV charging skills.

Frames: ``port`` has its origin at the centre of the socket opening on the housing face, z into
the socket, x to the right and y down as seen from the robot (docs/hardware.md). A TCP aligned
for insertion is ``port2base @ translation(0, 0, d)`` with no extra rotation.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Annotated, Any, Literal

import cv2
import numpy as np
from numpy.typing import NDArray
from pydantic import AfterValidator
from scipy.spatial.transform import Rotation

from executive.params import MissionFile, param
from executive.skill import SkillParams
from hardware.interface import CameraFrame, RobotState
from hardware.interface import CameraIntrinsics as HwIntrinsics
from hardware.transforms import invert, translation
from perception import images as perception_images
from perception.calibration.files import load_hand_eye
from perception.camera import CameraIntrinsics
from perception.errors import PerceptionError
from perception.tag import ArucoTagDetector, FeatureTagDetector, TagGeometry

FloatArray = NDArray[np.float64]


@lru_cache(maxsize=8)
def load_template(path: str) -> NDArray[np.uint8]:
    """The tag template as a grey image, with perception's size checks (the header is checked
    before decoding). Raises ValueError naming the file if it cannot be used."""
    try:
        return perception_images.load_template(path)
    except PerceptionError as exc:
        raise ValueError(f"expected a template image (PNG, JPEG), refused {exc}") from None


@lru_cache(maxsize=8)
def camera2flange_from(path: str) -> FloatArray:
    """The hand-eye result (4, 4) from a calibration file (read once). Raises ValueError."""
    try:
        return load_hand_eye(path)
    except PerceptionError as exc:
        raise ValueError(f"expected a hand-eye calibration file, found '{path}': {exc}") from None


def _template_ok(path: str | None) -> str | None:
    if path is not None:
        load_template(path)
    return path


def _hand_eye_ok(path: str) -> str:
    camera2flange_from(path)
    return path


TemplateFile = Annotated[MissionFile, AfterValidator(_template_ok)]
HandEyeFile = Annotated[MissionFile, AfterValidator(_hand_eye_ok)]


class PoseParam(SkillParams):
    """A rigid transform written in a mission: translation (m) and rotation vector (rad)."""

    translation_m: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m", doc="translation")
    rotvec_rad: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="rad", doc="rotation vector")

    def matrix(self) -> FloatArray:
        """The transform, shape (4, 4), metres."""
        out = np.eye(4)
        out[:3, :3] = Rotation.from_rotvec(self.rotvec_rad).as_matrix()
        out[:3, 3] = self.translation_m
        return out


class TagParams(SkillParams):
    """How to find the tag on the cover and where the port is relative to it."""

    template: TemplateFile | None = param(None, doc="template image of the tag (PNG; corners = A, B, C, D); "
                                         "required for feature detectors")
    tag_size_mm: tuple[float, float] = param((34.0, 24.0), unit="mm", doc="tag width (AB) x height (AD)")
    detector: Literal["sift", "orb", "akaze", "aruco"] = param("sift", doc="feature detector, or aruco")
    aruco_dictionary: str = param("DICT_4X4_50", doc="ArUco dictionary (detector: aruco)")
    aruco_id: int = param(7, ge=0, le=999, doc="ArUco marker id (detector: aruco)")
    aruco_side_mm: float = param(19.2, unit="mm", gt=0, le=200, doc="ArUco marker side (detector: aruco)")
    camera2flange: HandEyeFile = param(doc="hand-eye calibration file (chargehand calibrate hand-eye)")
    tag2port: PoseParam = param(doc="the tag frame in the port frame, cover closed")
    max_reprojection_error_px: float = param(2.5, unit="px", gt=0, le=20, doc="reject poses above this")


def validate_tag_params(p: TagParams) -> None:
    """Cross-field rule: feature detectors need a template."""
    if p.detector != "aruco" and p.template is None:
        raise ValueError(f"tag.template: expected a template image for detector '{p.detector}', found none")


@lru_cache(maxsize=8)
def _detector(template: str | None, size_mm: tuple[float, float], kind: str, dictionary: str, marker_id: int,
              side_mm: float, max_err_px: float) -> Any:
    geometry = TagGeometry(*size_mm)
    if kind == "aruco":
        offset = ((size_mm[0] - side_mm) / 2, (size_mm[1] - side_mm) / 2)
        return ArucoTagDetector(side_mm, marker_id, dictionary, max_reprojection_error_px=max_err_px,
                                marker_offset_mm=offset)
    return FeatureTagDetector(load_template(str(template)), geometry, detector=kind,
                              max_reprojection_error_px=max_err_px)


def tag_detector(p: TagParams) -> Any:
    """The detector for these params (built once per process and cached: template features
    are computed once)."""
    return _detector(p.template, tuple(p.tag_size_mm), p.detector, p.aruco_dictionary, p.aruco_id,
                     p.aruco_side_mm, p.max_reprojection_error_px)


def perception_camera(intrinsics: HwIntrinsics) -> CameraIntrinsics:
    """The robot camera's intrinsics in perception's type."""
    return CameraIntrinsics(np.asarray(intrinsics.camera_matrix, float), np.asarray(intrinsics.dist_coeffs, float),
                            (intrinsics.width_px, intrinsics.height_px))


def flange2base(state: RobotState, tcp2flange: FloatArray) -> FloatArray:
    """Flange pose from the TCP pose and the configured TCP offset, (4, 4)."""
    return state.tcp2base @ invert(tcp2flange)


def in_port(port2base: FloatArray, x_m: float, y_m: float, z_m: float) -> FloatArray:
    """TCP pose aligned with the port axes at port coordinates (x, y, z), (4, 4) in base."""
    return np.asarray(port2base, float) @ translation(x_m, y_m, z_m)


def tcp_in_port(state: RobotState, port2base: FloatArray) -> FloatArray:
    """TCP position in the port frame, (3,) m."""
    return (invert(np.asarray(port2base, float)) @ state.tcp2base)[:3, 3]


def average_poses(poses: list[FloatArray]) -> FloatArray:
    """Mean of rigid transforms: mean translation, chordal mean rotation."""
    out = np.eye(4)
    out[:3, 3] = np.mean([p[:3, 3] for p in poses], axis=0)
    out[:3, :3] = Rotation.from_matrix(np.array([p[:3, :3] for p in poses])).mean().as_matrix()
    return out


def frame_image(frame: CameraFrame) -> NDArray[np.uint8]:
    """The frame as BGR (what OpenCV-based detectors expect)."""
    return np.asarray(cv2.cvtColor(frame.image_rgb, cv2.COLOR_RGB2BGR), dtype=np.uint8)
