"""ArUco detector: same result type, accuracy on synthetic marker views, clear not-found."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from perception.camera import CameraIntrinsics
from perception.errors import InvalidInput, NotFoundReason, TagNotFound
from perception.geometry import matrix_from_rotvec_translation
from perception.tag import ArucoTagDetector, TagDetection, evaluate_tag_accuracy
from perception.tag.synthetic import make_background, random_tag_views

CAMERA = CameraIntrinsics.pinhole(600.0)
MARKER_MM = 24.0
QUIET_MM = 4.0  # one bit of a 4x4 marker with its border (6 bits over 24 mm)


def marker_views(detector: ArucoTagDetector, marker_id: int, count: int, seed: int) -> tuple[list, list, list]:
    """Views of the marker printed with a white quiet zone; truths for the marker frame (corner A)."""
    marker = detector.marker_image(marker_id, 240)
    pad = int(round(240 * QUIET_MM / MARKER_MM))
    printed = cv2.copyMakeBorder(marker, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    side = MARKER_MM + 2 * QUIET_MM
    views = random_tag_views(printed, count, CAMERA, seed=seed, tag_size_mm=(side, side))
    offset = matrix_from_rotvec_translation(np.zeros(3), [QUIET_MM / 1000.0, QUIET_MM / 1000.0, 0.0])
    truths = [view.tag2camera @ offset for view in views]
    corners = [CAMERA.project(detector.geometry.corners_m() @ t[:3, :3].T + t[:3, 3]) for t in truths]
    return [view.image for view in views], truths, corners


def test_accuracy_and_result_type() -> None:
    detector = ArucoTagDetector(MARKER_MM, marker_id=7)
    images, truths, corners = marker_views(detector, 7, 40, seed=2)
    report = evaluate_tag_accuracy(detector, images, truths, CAMERA, corners)
    assert report.detected == 40, report.summary()
    assert report.meets(1.0, 0.5), report.summary()
    detection = detector.detect(images[0], CAMERA)
    assert isinstance(detection, TagDetection)
    assert detection.marker_id == 7 and detection.detector == "aruco" and detection.corners_px.shape == (4, 2)


def test_refinement_beats_opencv_corners() -> None:
    refined = ArucoTagDetector(MARKER_MM, marker_id=3)
    plain = ArucoTagDetector(MARKER_MM, marker_id=3, refine=False, max_rotation_std_deg=5.0)
    images, truths, corners = marker_views(refined, 3, 30, seed=4)
    with_ecc = evaluate_tag_accuracy(refined, images, truths, CAMERA, corners)
    without = evaluate_tag_accuracy(plain, images, truths, CAMERA, corners)
    assert with_ecc.corner_error_px.median < without.corner_error_px.median
    assert with_ecc.position_error_mm.median < without.position_error_mm.median


def test_wrong_id_and_empty_image() -> None:
    detector = ArucoTagDetector(MARKER_MM, marker_id=9)
    images, _, _ = marker_views(detector, 5, 1, seed=1)
    with pytest.raises(TagNotFound, match=r"marker id 9 not seen \(found ids \[5\]\)") as caught:
        detector.detect(images[0], CAMERA)
    assert caught.value.reason is NotFoundReason.NO_MARKER
    with pytest.raises(TagNotFound) as empty:
        detector.detect(make_background((640, 480), np.random.default_rng(0)), CAMERA)
    assert empty.value.reason is NotFoundReason.NO_MARKER


def test_unknown_dictionary() -> None:
    with pytest.raises(InvalidInput, match="DICT_4X4_50"):
        ArucoTagDetector(dictionary="DICT_9X9_1")


def test_label_frame_offset() -> None:
    # a marker printed 7.4 mm right of and 2.4 mm below the label's corner A (the sim's layout)
    offset_mm = (7.4, 2.4)
    in_marker = ArucoTagDetector(MARKER_MM, marker_id=7)
    in_label = ArucoTagDetector(MARKER_MM, marker_id=7, marker_offset_mm=offset_mm)
    images, truths, _ = marker_views(in_marker, 7, 3, seed=8)
    for image, marker2camera in zip(images, truths):
        label2camera = in_label.detect(image, CAMERA).tag2camera
        # the label's corner A, seen from the marker frame, is at -offset
        expected = marker2camera[:3, :3] @ np.array([-offset_mm[0] / 1000.0, -offset_mm[1] / 1000.0, 0.0]) + marker2camera[:3, 3]
        np.testing.assert_allclose(label2camera[:3, 3], expected, atol=5e-4)
        np.testing.assert_allclose(label2camera[:3, :3], in_marker.detect(image, CAMERA).tag2camera[:3, :3], atol=1e-12)
