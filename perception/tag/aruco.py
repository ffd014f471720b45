"""ArUco marker detector (OpenCV ``cv2.aruco``) with the same result type as the feature detector.

Marker corners (OpenCV order: top-left, top-right, bottom-right, bottom-left of the marker as
printed) are the tag corners A, B, C, D, so the tag frame is the one of
:mod:`perception.tag.types` (origin at A, not at the marker centre as in OpenCV's own pose
helpers). ``marker_size_mm`` is the side of the black square. The four corners are refined by
ECC against the marker's own image (``generateImageMarker``) inside a white quiet zone of
``quiet_zone_bits`` (the print must guarantee that margin; with ``refine=False`` OpenCV's
sub-pixel corners are used as they are) and the pose is solved from a grid
through the refined homography, like the feature detector's.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.camera import CameraIntrinsics
from perception.errors import InvalidInput, NotFoundReason, TagNotFound
from perception.images import as_grey
from perception.tag.estimate import PoseFromHomography
from perception.tag.homography import check_homography, template_corners_px, transfer_rms_px
from perception.tag.refine import EccRefiner
from perception.tag.roi import search_box
from perception.tag.types import TagDetection, TagGeometry, TemplateMatch
from perception.tag.undistort import Undistorter

_MARKER_TEMPLATE_PX = 240


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    """A predefined dictionary by name, e.g. ``"DICT_4X4_50"``."""
    key = name.upper()
    if not key.startswith("DICT_") or not hasattr(cv2.aruco, key):
        raise InvalidInput(f"aruco dictionary: unknown name {name!r} "
                           "(e.g. DICT_4X4_50, DICT_6X6_250, DICT_APRILTAG_36h11)")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, key))


class ArucoTagDetector:
    """Finds one ArUco marker and returns its pose.

    Args:
        marker_size_mm: side of the marker's black square, mm.
        marker_id: the id to accept (None: the first marker found, in OpenCV's order).
        dictionary: predefined dictionary name.
        refine: ECC refinement against the rendered marker (off: OpenCV's sub-pixel corners).
        max_reprojection_error_px: reject poses whose corner RMS reprojection error exceeds it.
        max_rotation_std_deg: with ``refine=False`` only: reject poses whose rotation standard
            deviation predicted from the four corners exceeds it.
        quiet_zone_bits: white margin around the marker that the print guarantees, in marker
            bits (cells); the ECC template includes it. 0.5 suits a 19.2 mm marker centred on a
            24 mm high label (2.4 mm margin, 0.75 bit).
        marker_offset_mm: position of the marker's corner A in the tag (label) frame, mm; the
            returned ``tag2camera`` is then the label's (corner A of the label), so ports can be
            given relative to the label as for feature tags. ``corners_px`` stay the marker's.
    """

    def __init__(
        self,
        marker_size_mm: float = 24.0,
        marker_id: int | None = None,
        dictionary: str = "DICT_4X4_50",
        refine: bool = True,
        max_reprojection_error_px: float = 2.0,
        max_rotation_std_deg: float = 1.0,
        quiet_zone_bits: float = 0.5,
        marker_offset_mm: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.name = "aruco"
        self.geometry = TagGeometry(marker_size_mm, marker_size_mm)
        self.marker_id = marker_id
        self.dictionary_name = dictionary
        self._dictionary = aruco_dictionary(dictionary)
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(self._dictionary, parameters)
        self._template_size_px = (_MARKER_TEMPLATE_PX, _MARKER_TEMPLATE_PX)
        self._pad_px = max(2, round(quiet_zone_bits * _MARKER_TEMPLATE_PX / (self._dictionary.markerSize + 2)))
        self._tag2marker = np.eye(4)
        self._tag2marker[:2, 3] = -np.asarray(marker_offset_mm, dtype=np.float64) / 1000.0
        self._refine = refine
        self._pose = PoseFromHomography(self.geometry, self._template_size_px, max_reprojection_error_px,
                                        require_refinement=refine, max_rotation_std_deg=max_rotation_std_deg)
        self._undistorter = Undistorter()
        self._refiners: dict[int, EccRefiner] = {}

    def marker_image(self, marker_id: int, side_px: int = _MARKER_TEMPLATE_PX) -> NDArray[np.uint8]:
        """The marker as printed (black square edge to edge), uint8, shape (side_px, side_px)."""
        marker = cv2.aruco.generateImageMarker(self._dictionary, marker_id, side_px, borderBits=1)
        return np.asarray(marker, dtype=np.uint8)

    def detect(
        self,
        image: NDArray,
        camera: CameraIntrinsics,
        roi_px: ArrayLike | None = None,
        predicted_tag2camera: ArrayLike | None = None,
    ) -> TagDetection:
        """Locate the marker; arguments as :meth:`FeatureTagDetector.detect`.

        Raises:
            TagNotFound: NO_MARKER, DEGENERATE_HOMOGRAPHY or REPROJECTION_ERROR.
        """
        grey = self._undistorter.apply(as_grey(image), camera)
        box = search_box(roi_px, predicted_tag2camera, camera, self.geometry)
        x0, y0 = (box[0], box[1]) if box is not None else (0, 0)
        region = grey if box is None else grey[box[1]:box[3], box[0]:box[2]]
        corners_list, ids, _ = self._detector.detectMarkers(region)
        if ids is None or len(ids) == 0:
            where = "region of interest" if box else "image"
            raise TagNotFound(NotFoundReason.NO_MARKER, f"no {self.dictionary_name} marker in the {where}")
        found = [int(i) for i in np.asarray(ids).ravel()]
        if self.marker_id is not None and self.marker_id not in found:
            raise TagNotFound(NotFoundReason.NO_MARKER, f"marker id {self.marker_id} not seen (found ids {found})")
        index = found.index(self.marker_id) if self.marker_id is not None else 0
        marker_id = found[index]
        corners = np.asarray(corners_list[index], dtype=np.float64).reshape(4, 2) + np.array([x0, y0])
        template_corners = template_corners_px(self._template_size_px)
        homography = cv2.getPerspectiveTransform(template_corners.astype(np.float32),
                                                 corners.astype(np.float32)).astype(np.float64)
        check_homography(homography, self._template_size_px)
        match = TemplateMatch(homography, corners, 4, 4, 0.0, False, roi_px=box,
                              template_points_px=template_corners, image_points_px=corners)
        if self._refine:
            pad = self._pad_px
            from_padded = np.array([[1.0, 0.0, -pad], [0.0, 1.0, -pad], [0.0, 0.0, 1.0]])
            refined = self._refiner_for(marker_id).refine(grey, homography @ from_padded)
            if refined is not None:
                refined_h = refined.homography @ np.linalg.inv(from_padded)
                refined_h /= refined_h[2, 2]
                refined_corners = check_homography(refined_h, self._template_size_px)
                transfer = transfer_rms_px(refined_h, template_corners, corners)
                match = TemplateMatch(refined_h, refined_corners, 4, 4, transfer, True, refined.correlation, box,
                                      template_points_px=template_corners, image_points_px=corners)
        detection = self._pose(match, camera, self.name, marker_id)
        if np.any(self._tag2marker[:2, 3] != 0.0):
            detection = replace(detection, tag2camera=detection.tag2camera @ self._tag2marker)
        return detection

    def _refiner_for(self, marker_id: int) -> EccRefiner:
        """ECC against the marker inside its white quiet zone."""
        if marker_id not in self._refiners:
            pad = self._pad_px
            marker = self.marker_image(marker_id)
            padded = cv2.copyMakeBorder(marker, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
            self._refiners[marker_id] = EccRefiner(np.asarray(padded, dtype=np.uint8))
        return self._refiners[marker_id]
