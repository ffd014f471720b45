"""Feature template matching on real photographs with ground truth (graf) and in clutter (box)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from perception.images import load_image
from perception.tag import FeatureTagDetector
from perception.tag.homography import apply_homography, template_corners_px

# a 300 x 300 px region of graf1 (the two characters) as the "tag"
CROP = (250, 150, 550, 450)
# a small 100 x 70 px region: plain SIFT gets only 6 ratio-test matches on graf3's ~40 degree view
SMALL_CROP = (400, 300, 500, 370)


def crop_and_truth(graf_dir: Path, crop: tuple[int, int, int, int], index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x0, y0, x1, y1 = crop
    template = load_image(graf_dir / "graf1.png")[y0:y1, x0:x1].copy()
    homography = np.loadtxt(graf_dir / f"H1to{index}p")
    truth = apply_homography(homography, template_corners_px((x1 - x0, y1 - y0)) + [x0, y0])
    return template, load_image(graf_dir / f"graf{index}.png"), truth


@pytest.mark.parametrize("index", [2, 3])
def test_graf_corners_within_2px(graf_dir: Path, index: int) -> None:
    template, image, truth = crop_and_truth(graf_dir, CROP, index)
    match = FeatureTagDetector(template).match(image)
    errors = np.linalg.norm(match.corners_px - truth, axis=1)
    assert match.refined
    assert errors.max() < 2.0, errors
    # the ground-truth homography itself is good to ~0.5 px; the fit should be comparable
    assert np.median(errors) < 1.0, errors


def test_graf3_small_crop_needs_affine_views(graf_dir: Path) -> None:
    template, image, truth = crop_and_truth(graf_dir, SMALL_CROP, 3)
    # SIFT descriptors are not affine invariant: simulated tilts of the template (ASIFT) fix it
    match = FeatureTagDetector(template, affine_tilts=(np.sqrt(2.0),)).match(image)
    assert match.inlier_count >= 15
    assert np.linalg.norm(match.corners_px - truth, axis=1).max() < 2.0


def test_graf2_small_crop_plain_sift(graf_dir: Path) -> None:
    template, image, truth = crop_and_truth(graf_dir, SMALL_CROP, 2)
    match = FeatureTagDetector(template).match(image)
    assert np.linalg.norm(match.corners_px - truth, axis=1).max() < 2.0


def test_box_in_clutter(box_dir: Path) -> None:
    template = load_image(box_dir / "box.png")
    scene = load_image(box_dir / "box_in_scene.png")
    match = FeatureTagDetector(template).match(scene)
    # the README's approximate corners (no ground truth): within a few pixels
    expected = np.array([[119, 161], [284, 175], [268, 298], [90, 272]], dtype=np.float64)
    assert np.linalg.norm(match.corners_px - expected, axis=1).max() < 6.0
    assert match.inlier_count >= 40
    assert match.inlier_count >= 0.8 * match.match_count


def test_box_colour_input_equals_grey(box_dir: Path) -> None:
    template = cv2.imread(str(box_dir / "box.png"), cv2.IMREAD_COLOR)
    scene = cv2.imread(str(box_dir / "box_in_scene.png"), cv2.IMREAD_COLOR)
    colour = FeatureTagDetector(template).match(scene)
    grey = FeatureTagDetector(load_image(box_dir / "box.png")).match(load_image(box_dir / "box_in_scene.png"))
    np.testing.assert_allclose(colour.corners_px, grey.corners_px, atol=0.05)
