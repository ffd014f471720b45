"""Tag geometry and detection results shared by every tag detector.

Tag frame (the paper's, with y along AD): origin at corner A, x along AB, y along AD, z = x cross
y (into the cover when the tag is seen from the front). Corners, in millimetres:
A(0, 0, 0), B(w, 0, 0), C(w, h, 0), D(0, h, 0), default w x h = 34 x 24 mm. A feature template's
outer image corners map to A, B, C, D: in pixel-edge coordinates these are (0, 0), (W, 0),
(W, H), (0, H); in OpenCV's pixel-centre coordinates (used for every pixel position in this
package) they are (-0.5, -0.5), (W - 0.5, -0.5), (W - 0.5, H - 0.5), (-0.5, H - 0.5), and the
template pixel centred at (u, v) is the tag point ((u + 0.5) w / W, (v + 0.5) h / H, 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from perception.errors import InvalidInput

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TagGeometry:
    """Physical size of a rectangular tag (millimetres)."""

    width_mm: float = 34.0  #: length of AB
    height_mm: float = 24.0  #: length of AD

    def __post_init__(self) -> None:
        if not (self.width_mm > 0 and self.height_mm > 0):
            raise InvalidInput(f"tag size must be positive, got {self.width_mm} x {self.height_mm} mm")

    @classmethod
    def parse(cls, text: str) -> TagGeometry:
        """Parse ``"34x24"`` (millimetres, width x height)."""
        parts = text.lower().replace("mm", "").split("x")
        try:
            width, height = (float(p) for p in parts)
        except ValueError:
            raise InvalidInput(f"tag size: expected WIDTHxHEIGHT in mm such as '34x24', got {text!r}") from None
        return cls(width, height)

    def corners_m(self) -> FloatArray:
        """A, B, C, D in the tag frame, metres, shape (4, 3)."""
        w, h = self.width_mm / 1000.0, self.height_mm / 1000.0
        return np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], dtype=np.float64)

    def grid_m(self, count_per_side: int) -> FloatArray:
        """A regular grid of tag-plane points including the corners, metres, shape (n*n, 3)."""
        u = np.linspace(0.0, self.width_mm / 1000.0, count_per_side)
        v = np.linspace(0.0, self.height_mm / 1000.0, count_per_side)
        uu, vv = np.meshgrid(u, v)
        return np.column_stack([uu.ravel(), vv.ravel(), np.zeros(uu.size)])

    @property
    def size_mm(self) -> tuple[float, float]:
        """(width, height) in millimetres."""
        return (self.width_mm, self.height_mm)


@dataclass(frozen=True)
class TemplateMatch:
    """A template located in an image by a homography (no camera model involved).

    Attributes:
        homography: template pixels -> image pixels, 3x3 (image pixels are undistorted when
            the detector was given a camera with distortion).
        corners_px: image positions of the template corners A, B, C, D, shape (4, 2), px, in
            the coordinates of the image passed in.
        match_count: ratio-test matches.
        inlier_count: RANSAC inliers among them.
        inlier_rms_px: RMS transfer error of the inliers under the final homography, px.
        refined: True when the photometric (ECC) sub-pixel refinement converged and was kept.
        ecc_correlation: the ECC correlation coefficient (None when not run).
        roi_px: (x0, y0, x1, y1) searched for features, or None for the full frame.
        feature_scale: resolution factor the features were detected at (1: full resolution).
        template_points_px: inlier positions in the template, shape (N, 2), px.
        image_points_px: inlier positions in the image, shape (N, 2), px.
    """

    homography: FloatArray
    corners_px: FloatArray
    match_count: int
    inlier_count: int
    inlier_rms_px: float
    refined: bool
    ecc_correlation: float | None = None
    roi_px: tuple[int, int, int, int] | None = None
    feature_scale: float = 1.0
    template_points_px: FloatArray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    image_points_px: FloatArray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)


@dataclass(frozen=True)
class TagDetection:
    """A located tag with its pose.

    Attributes:
        tag2camera: tag frame -> camera optical frame, 4x4, metres.
        corners_px: image positions of A, B, C, D, shape (4, 2), px, in the image passed in
            (distortion included).
        inlier_count: feature inliers (4 for ArUco: the corners).
        reprojection_error_px: RMS distance between the measured points (feature inliers, or
            ArUco corners) and their reprojection under the final pose, px.
        detector: ``"sift"``, ``"orb"``, ``"akaze"`` or ``"aruco"``.
        match: the homography stage (None for ArUco).
        ippe_disagreement_deg: rotation angle between the refined EPnP pose and the refined
            IPPE pose (a cross-check; large values flag the planar two-fold ambiguity).
        marker_id: ArUco id (None for feature tags).
        position_std_mm: largest position standard deviation predicted to first order from the
            measured points alone (feature inliers or marker corners, their RMS as noise), mm.
            An upper bound for refined detections, which use every tag pixel.
        rotation_std_deg: the same for the rotation, degrees.
    """

    tag2camera: FloatArray
    corners_px: FloatArray
    inlier_count: int
    reprojection_error_px: float
    detector: str
    match: TemplateMatch | None = None
    ippe_disagreement_deg: float = 0.0
    marker_id: int | None = None
    position_std_mm: float = float("nan")
    rotation_std_deg: float = float("nan")

    def roi_px(self, margin_fraction: float = 0.5, min_margin_px: float = 24.0) -> tuple[float, float, float, float]:
        """A search box (x0, y0, x1, y1) around these corners for the next frame, px."""
        low, high = self.corners_px.min(axis=0), self.corners_px.max(axis=0)
        margin = np.maximum((high - low) * margin_fraction, min_margin_px)
        return (float(low[0] - margin[0]), float(low[1] - margin[1]),
                float(high[0] + margin[0]), float(high[1] + margin[1]))

    @property
    def distance_m(self) -> float:
        """Distance from the camera centre to tag corner A, metres."""
        return float(np.linalg.norm(self.tag2camera[:3, 3]))
