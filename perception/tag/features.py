"""Feature detectors and ratio-test matching (SIFT, ORB, AKAZE) for template matching.

AKAZE is not part of the main OpenCV 5 build (it moved to opencv-contrib); asking for it there
raises :class:`~perception.errors.DetectorUnavailable` with that explanation.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.errors import DetectorUnavailable, InvalidInput

FEATURE_DETECTORS = ("sift", "orb", "akaze")

#: default Lowe ratios per detector (SIFT: Lowe 2004; binary descriptors need a looser one)
DEFAULT_RATIO = {"sift": 0.75, "orb": 0.8, "akaze": 0.8}


@dataclass(frozen=True)
class Features:
    """Keypoints of one image: positions (N, 2) px and descriptors (N, D)."""

    points_px: NDArray[np.float64]
    descriptors: NDArray

    def __len__(self) -> int:
        return int(self.points_px.shape[0])

    def shifted(self, offset_px: tuple[float, float]) -> Features:
        """The same features with ``offset_px`` (dx, dy) added to the positions."""
        return Features(self.points_px + np.asarray(offset_px, dtype=np.float64), self.descriptors)


def akaze_available() -> bool:
    """True when this OpenCV build provides AKAZE."""
    return hasattr(cv2, "AKAZE_create") or hasattr(getattr(cv2, "xfeatures2d", None), "AKAZE_create")


def create_feature_detector(name: str, max_features: int | None = None) -> cv2.Feature2D:
    """Build an OpenCV detector+descriptor by name (``sift`` | ``orb`` | ``akaze``).

    ``max_features`` caps SIFT/ORB keypoints (None: SIFT unlimited, ORB 1500).
    """
    key = name.lower()
    if key == "sift":
        return cv2.SIFT.create(nfeatures=max_features or 0)
    if key == "orb":
        return cv2.ORB.create(nfeatures=max_features or 1500)
    if key == "akaze":
        if hasattr(cv2, "AKAZE_create"):
            return cv2.AKAZE_create()
        contrib = getattr(cv2, "xfeatures2d", None)
        if contrib is not None and hasattr(contrib, "AKAZE_create"):
            return contrib.AKAZE_create()
        raise DetectorUnavailable(
            f"AKAZE is not available in OpenCV {cv2.__version__} (OpenCV 5 moved it to "
            "opencv-contrib-python); use 'sift' or 'orb', or install the contrib build"
        )
    raise InvalidInput(f"detector: expected one of {', '.join(FEATURE_DETECTORS)}, got {name!r}")


def descriptor_norm(name: str) -> int:
    """The OpenCV norm for a detector's descriptors (L2 for SIFT, Hamming for binary ones)."""
    return cv2.NORM_L2 if name.lower() == "sift" else cv2.NORM_HAMMING


def detect_features(detector: cv2.Feature2D, image: NDArray[np.uint8],
                    mask: NDArray[np.uint8] | None = None) -> Features:
    """Detect and describe keypoints of a grey uint8 image."""
    keypoints, descriptors = detector.detectAndCompute(image, mask)
    if descriptors is None or not keypoints:
        return Features(np.zeros((0, 2)), np.zeros((0, 0), np.float32))
    points = np.array([kp.pt for kp in keypoints], dtype=np.float64)
    return Features(points, descriptors)


def ratio_matches(
    matcher: cv2.DescriptorMatcher, query: Features, train: Features, ratio: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lowe ratio-test matches of ``query`` (template) against ``train`` (image).

    Each template keypoint keeps its best image match when it is clearly better than the
    second best (``d1 < ratio * d2``); an image keypoint claimed by several template keypoints
    keeps only the closest claim. Returns (template points (M, 2), image points (M, 2)), px.
    """
    if len(query) < 2 or len(train) < 2:
        return np.zeros((0, 2)), np.zeros((0, 2))
    pairs = matcher.knnMatch(query.descriptors, train.descriptors, k=2)
    best: dict[int, tuple[float, int]] = {}
    for pair in pairs:
        if len(pair) < 2:
            continue
        first, second = pair
        if first.distance < ratio * second.distance:
            claim = best.get(first.trainIdx)
            if claim is None or first.distance < claim[0]:
                best[first.trainIdx] = (first.distance, first.queryIdx)
    if not best:
        return np.zeros((0, 2)), np.zeros((0, 2))
    train_idx = np.fromiter(best.keys(), dtype=np.int64)
    query_idx = np.array([best[i][1] for i in train_idx], dtype=np.int64)
    return query.points_px[query_idx], train.points_px[train_idx]
