"""Feature tag detector on synthetic views with known pose (f = 600 px, 640x480, 0.2 m)."""

from __future__ import annotations

import numpy as np
import pytest

from perception.camera import CameraIntrinsics
from perception.errors import DetectorUnavailable, NotFoundReason, TagNotFound
from perception.geometry import matrix_from_rotvec_translation, pose_error
from perception.tag import FeatureTagDetector, TagGeometry, akaze_available, evaluate_tag_accuracy
from perception.tag.synthetic import distort_image, make_background, make_tag_template, random_tag_views, render_tag_view

CAMERA = CameraIntrinsics.pinhole(600.0)


@pytest.fixture(scope="module")
def detector(tag_template: np.ndarray) -> FeatureTagDetector:
    return FeatureTagDetector(tag_template)


@pytest.fixture(scope="module")
def views(tag_template: np.ndarray) -> list:
    return random_tag_views(tag_template, 100, CAMERA, seed=11, distance_m=0.2, blur_sigma_px=0.6, noise_sigma=2.0)


def test_accuracy_target_over_100_views(detector: FeatureTagDetector, views: list) -> None:
    report = evaluate_tag_accuracy(detector, [v.image for v in views], [v.tag2camera for v in views], CAMERA,
                                   [v.corners_px for v in views])
    assert report.detected == 100, report.summary()
    # the target: position <= 1 mm, rotation <= 0.5 deg at 0.2 m; every view, not the median
    assert report.meets(max_position_error_mm=1.0, max_rotation_error_deg=0.5), report.summary()
    assert report.corner_error_px.max < 0.3, report.summary()


def test_prior_roi_gives_the_same_pose(detector: FeatureTagDetector, views: list) -> None:
    for view in views[:10]:
        full = detector.detect(view.image, CAMERA)
        # a prior 5 mm and 3 degrees off, as an approach pose would give
        prior = view.tag2camera @ matrix_from_rotvec_translation([0.0, np.radians(3.0), 0.0], [0.005, -0.003, 0.004])
        tracked = detector.detect(view.image, CAMERA, predicted_tag2camera=prior)
        assert tracked.match is not None and tracked.match.roi_px is not None
        translation_m, rotation_deg = pose_error(tracked.tag2camera, full.tag2camera)
        assert translation_m < 1e-4 and rotation_deg < 0.05
        again = detector.detect(view.image, CAMERA, roi_px=tracked.roi_px())
        assert pose_error(again.tag2camera, full.tag2camera)[0] < 1e-4


def test_wrong_roi_without_fallback_is_not_found(tag_template: np.ndarray, views: list) -> None:
    strict = FeatureTagDetector(tag_template, fallback_to_full_frame=False)
    view = views[0]
    far_corner = (0, 0, 80, 80) if view.corners_px[:, 0].min() > 200 else (560, 400, 640, 480)
    with pytest.raises(TagNotFound) as caught:
        strict.detect(view.image, CAMERA, roi_px=far_corner)
    assert caught.value.reason in (NotFoundReason.NO_FEATURES, NotFoundReason.TOO_FEW_MATCHES, NotFoundReason.TOO_FEW_INLIERS)
    # with the default fallback the full frame is searched
    found = FeatureTagDetector(tag_template).detect(view.image, CAMERA, roi_px=far_corner)
    assert pose_error(found.tag2camera, view.tag2camera)[0] < 1e-3


def test_image_without_tag_is_not_found(detector: FeatureTagDetector) -> None:
    background = make_background((640, 480), np.random.default_rng(3))
    with pytest.raises(TagNotFound) as caught:
        detector.detect(background, CAMERA)
    assert caught.value.reason in (NotFoundReason.NO_FEATURES, NotFoundReason.TOO_FEW_MATCHES, NotFoundReason.TOO_FEW_INLIERS)
    assert "tag not found" in str(caught.value)


def test_other_label_is_not_found(views: list) -> None:
    # a different label (another seed) must not be "found" in these views
    other = FeatureTagDetector(make_tag_template(340, 240, seed=7))
    for view in views[:10]:
        with pytest.raises(TagNotFound):
            other.detect(view.image, CAMERA)


def test_lens_distortion_is_removed(tag_template: np.ndarray) -> None:
    camera = CameraIntrinsics(CAMERA.camera_matrix_px, np.array([-0.25, 0.08, 0.0, 0.0, 0.0]), (640, 480))
    detector = FeatureTagDetector(tag_template)
    for pose_view in random_tag_views(tag_template, 5, CAMERA, seed=21, noise_sigma=0.0):
        image = distort_image(pose_view.image, camera)
        detection = detector.detect(image, camera)
        translation_m, rotation_deg = pose_error(detection.tag2camera, pose_view.tag2camera)
        assert translation_m < 5e-4 and rotation_deg < 0.5
        np.testing.assert_allclose(detection.corners_px, camera.distort_pixels(pose_view.corners_px), atol=0.3)


def test_orb_is_selectable_and_never_silently_wrong(tag_template: np.ndarray, views: list) -> None:
    orb = FeatureTagDetector(tag_template, detector="orb", search_scale=1.0)
    detected = 0
    for view in views[:30]:
        try:
            detection = orb.detect(view.image, CAMERA)
        except TagNotFound:
            continue
        detected += 1
        translation_m, rotation_deg = pose_error(detection.tag2camera, view.tag2camera)
        assert translation_m < 1e-3 and rotation_deg < 0.5
    assert detected >= 25


def test_unrefined_mode_gates_on_predicted_uncertainty(tag_template: np.ndarray, views: list) -> None:
    plain = FeatureTagDetector(tag_template, refine=False)
    for view in views[:20]:
        try:
            detection = plain.detect(view.image, CAMERA)
        except TagNotFound as error:
            assert error.reason in (NotFoundReason.UNCERTAIN_POSE, NotFoundReason.TOO_FEW_INLIERS, NotFoundReason.TOO_FEW_MATCHES)
            continue
        assert detection.rotation_std_deg <= 0.5
        # the predicted spread is honest: the error is within a few standard deviations
        assert pose_error(detection.tag2camera, view.tag2camera)[1] < 4 * detection.rotation_std_deg + 0.1


def test_akaze_request_is_clear(tag_template: np.ndarray) -> None:
    if akaze_available():
        assert FeatureTagDetector(tag_template, detector="akaze").name == "akaze"
    else:
        with pytest.raises(DetectorUnavailable, match="opencv-contrib"):
            FeatureTagDetector(tag_template, detector="akaze")


def test_render_truth_is_self_consistent(tag_template: np.ndarray) -> None:
    pose = matrix_from_rotvec_translation([0.1, -0.2, 0.05], [-0.017, -0.012, 0.2])
    view = render_tag_view(tag_template, pose, CAMERA)
    corners = CAMERA.project(TagGeometry().corners_m() @ pose[:3, :3].T + pose[:3, 3])
    np.testing.assert_allclose(view.corners_px, corners, atol=1e-9)
