"""Feature-based tag detector: template features built once, pose from the refined homography.

Pipeline per frame: (undistort when the camera has distortion) -> features in the region of
interest (or the whole frame) -> ratio-test matches -> RANSAC homography -> ECC sub-pixel
refinement -> a 7x7 grid of tag points mapped through the homography -> EPnP + LM (IPPE + LM as
cross-check) -> quality checks. Any failed step raises :class:`TagNotFound` with the reason; no
pose is returned that fails the checks.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.camera import CameraIntrinsics
from perception.errors import TagNotFound
from perception.images import as_grey
from perception.tag.estimate import PoseFromHomography
from perception.tag.matcher import TemplateMatcher
from perception.tag.roi import Box, box_around_points, clip_box, search_box
from perception.tag.types import TagDetection, TagGeometry, TemplateMatch
from perception.tag.undistort import Undistorter

#: the EV charging-port label, 34 x 24 mm (an immutable default)
DEFAULT_GEOMETRY = TagGeometry()

FloatArray = NDArray[np.float64]


class FeatureTagDetector:
    """Finds a textured tag from its template image and returns its pose.

    Args:
        template: grey or BGR uint8 template; its corners (0, 0), (W, 0), (W, H), (0, H) are the
            tag corners A, B, C, D.
        geometry: physical tag size (default 34 x 24 mm).
        detector: ``"sift"`` (default), ``"orb"`` or ``"akaze"``.
        search_scale: when below 1, a frame without a prior is first searched at this
            resolution, then at full resolution around what was found (coarse to fine); the
            full frame at full resolution is the last resort. 1.0 searches the full frame at
            full resolution directly.
        roi_margin_fraction: growth of a predicted tag box on each side, fraction of its size.
        fallback_to_full_frame: search the whole frame when the region of interest fails.
        max_reprojection_error_px: reject poses whose inlier RMS reprojection error exceeds it.
        grid_points_per_side: tag-plane grid mapped through the homography for the pose.
        max_rotation_std_deg: with ``refine=False`` only: reject poses whose rotation standard
            deviation predicted from the inliers exceeds it (with refinement on, a pose is only
            returned when the refinement converged).
        **matcher_options: ``ratio``, ``max_features``, ``min_inliers``, ``ransac_threshold_px``,
            ``refine`` (see :class:`TemplateMatcher`).
    """

    def __init__(
        self,
        template: NDArray[np.uint8],
        geometry: TagGeometry = DEFAULT_GEOMETRY,
        detector: str = "sift",
        search_scale: float = 0.5,
        roi_margin_fraction: float = 0.5,
        fallback_to_full_frame: bool = True,
        max_reprojection_error_px: float = 2.5,
        grid_points_per_side: int = 7,
        max_rotation_std_deg: float = 0.5,
        **matcher_options: Any,
    ) -> None:
        self.geometry = geometry
        self.matcher = TemplateMatcher(as_grey(template, "template"), detector=detector, **matcher_options)
        self.name = self.matcher.detector_name
        self.search_scale = search_scale
        self.roi_margin_fraction = roi_margin_fraction
        self.fallback_to_full_frame = fallback_to_full_frame
        self.max_reprojection_error_px = max_reprojection_error_px
        self._pose = PoseFromHomography(
            geometry, self.matcher.template_size_px, max_reprojection_error_px, grid_points_per_side,
            require_refinement=bool(matcher_options.get("refine", True)), max_rotation_std_deg=max_rotation_std_deg,
        )
        self._undistorter = Undistorter()

    def match(self, image: NDArray, roi_px: ArrayLike | None = None) -> TemplateMatch:
        """Homography stage only (no camera): template corners in ``image`` pixel coordinates."""
        grey = as_grey(image)
        box = clip_box(roi_px, (grey.shape[1], grey.shape[0])) if roi_px is not None else None
        return self._search(grey, box)

    def detect(
        self,
        image: NDArray,
        camera: CameraIntrinsics,
        roi_px: ArrayLike | None = None,
        predicted_tag2camera: ArrayLike | None = None,
    ) -> TagDetection:
        """Locate the tag and return its pose.

        Args:
            image: grey or BGR uint8 frame from ``camera``.
            camera: intrinsics; distortion is removed before matching.
            roi_px: search box (x0, y0, x1, y1) in pixels, e.g. around the last detection.
            predicted_tag2camera: predicted tag pose (4x4, metres); its projection plus a
                margin becomes the search box. Ignored when ``roi_px`` is given.

        Raises:
            TagNotFound: with the reason of the last failed step.
        """
        grey = self._undistorter.apply(as_grey(image), camera)
        box = search_box(roi_px, predicted_tag2camera, camera, self.geometry, self.roi_margin_fraction)
        match = self._search(grey, box)
        return self._pose(match, camera, self.name)

    def _search(self, grey: NDArray[np.uint8], box: Box | None) -> TemplateMatch:
        """ROI first (when given), then coarse-to-fine over the frame, then the full frame."""
        size = (grey.shape[1], grey.shape[0])
        if box is not None:
            try:
                return self.matcher.match(grey, box)
            except TagNotFound:
                if not self.fallback_to_full_frame:
                    raise
        if self.search_scale < 1.0:
            try:
                coarse = self.matcher.locate(grey, None, self.search_scale, coarse=True)
            except TagNotFound:
                pass
            else:
                refined = self.matcher.refine(grey, coarse)
                if refined.refined and refined.inlier_count >= self.matcher.min_inliers:
                    return refined
                try:
                    return self.matcher.match(grey, clip_box(box_around_points(coarse.corners_px, 0.25, 16.0), size))
                except TagNotFound:
                    pass
        return self.matcher.match(grey, None)
