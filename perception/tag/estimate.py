"""From a template homography to a checked tag pose (shared by the feature and ArUco detectors)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from perception.camera import CameraIntrinsics
from perception.errors import NotFoundReason, TagNotFound
from perception.tag.homography import apply_homography, template_corners_px, template_to_tag_m
from perception.tag.pose import pose_std, solve_planar_pose
from perception.tag.types import TagDetection, TagGeometry, TemplateMatch

FloatArray = NDArray[np.float64]


class PoseFromHomography:
    """Turns a :class:`TemplateMatch` (in undistorted pixels) into a :class:`TagDetection`.

    A ``grid_points_per_side`` x ``grid_points_per_side`` grid of tag points is mapped through
    the homography and the pose solved from all of them (EPnP + LM, IPPE + LM cross-check);
    many points through the homography constrain the rotation far better than the 4 corners.

    Checks (each raises :class:`TagNotFound`):
    - REFINEMENT_FAILED: the homography was not photometrically refined and ``require_refinement``
      is set. Feature positions alone leave the perspective part of a small tag's homography
      loose: a match with 100 inliers at 1 px RMS was measured giving a pose 49 degrees off.
    - UNCERTAIN_POSE: unrefined and the rotation standard deviation predicted from the measured
      points (first order, their RMS as noise) exceeds ``max_rotation_std_deg``.
    - REPROJECTION_ERROR: the pose does not reproduce the homography grid within
      ``max_reprojection_error_px`` RMS (no rigid tag of this size makes this homography: a
      wrong match, wrong tag size or wrong intrinsics), or the measured points (feature inliers
      or marker corners) do not reproject within ``max_reprojection_error_px / feature_scale``.
    """

    def __init__(self, geometry: TagGeometry, template_size_px: tuple[int, int], max_reprojection_error_px: float,
                 grid_points_per_side: int = 7, require_refinement: bool = True,
                 max_rotation_std_deg: float = 0.5) -> None:
        self.geometry = geometry
        self.require_refinement = require_refinement
        self.max_rotation_std_deg = max_rotation_std_deg
        self.template_size_px = template_size_px
        self.max_reprojection_error_px = max_reprojection_error_px
        self._template_to_tag_m = template_to_tag_m(template_size_px, geometry.size_mm)
        grid_m = geometry.grid_m(grid_points_per_side)
        to_template = np.asarray(np.linalg.inv(self._template_to_tag_m), dtype=np.float64)
        self._grid_template_px = apply_homography(to_template, grid_m[:, :2])

    def tag_points_m(self, template_points_px: FloatArray) -> FloatArray:
        """Template pixels (N, 2) -> tag-plane points (N, 3), metres."""
        points = np.asarray(template_points_px, dtype=np.float64).reshape(-1, 2)
        planar = apply_homography(self._template_to_tag_m, points)
        return np.column_stack([planar, np.zeros(len(planar))])

    def __call__(self, match: TemplateMatch, camera: CameraIntrinsics, detector: str,
                 marker_id: int | None = None) -> TagDetection:
        if self.require_refinement and not match.refined:
            raise TagNotFound(
                NotFoundReason.REFINEMENT_FAILED,
                f"the photometric (ECC) refinement of the {match.inlier_count}-inlier homography did not converge "
                "or moved the corners too far; the unrefined pose is not trusted",
            )
        grid_image = apply_homography(match.homography, self._grid_template_px)
        pose = solve_planar_pose(self.tag_points_m(self._grid_template_px), grid_image, camera.camera_matrix_px, None)
        if pose is None:
            raise TagNotFound(NotFoundReason.DEGENERATE_HOMOGRAPHY, "no pose puts the tag in front of the camera")
        if pose.rms_px > self.max_reprojection_error_px:
            raise TagNotFound(
                NotFoundReason.REPROJECTION_ERROR,
                f"no rigid pose of a {self.geometry.width_mm:g}x{self.geometry.height_mm:g} mm tag explains the "
                f"homography: RMS {pose.rms_px:.2f} px > {self.max_reprojection_error_px:.2f} px "
                "(wrong match, wrong tag size or wrong intrinsics)",
            )
        rotation, translation = pose.object2camera[:3, :3], pose.object2camera[:3, 3]
        camera_points = self.tag_points_m(match.template_points_px) @ rotation.T + translation
        projected = camera_points @ camera.camera_matrix_px.T
        projected = projected[:, :2] / projected[:, 2:3]
        rms = float(np.sqrt(np.mean(np.sum((projected - match.image_points_px) ** 2, axis=1))))
        limit = self.max_reprojection_error_px / match.feature_scale
        if rms > limit:
            raise TagNotFound(NotFoundReason.REPROJECTION_ERROR,
                              f"RMS reprojection error of the measured points {rms:.2f} px > {limit:.2f} px")
        count = len(match.image_points_px)
        sigma_px = max(rms * np.sqrt(2 * count / max(2 * count - 6, 1)), 0.1)  # unbiased: 6 pose parameters fitted
        position_std_mm, rotation_std_deg = pose_std(
            self.tag_points_m(match.template_points_px), match.image_points_px, pose.object2camera,
            camera.camera_matrix_px, sigma_px,
        )
        if not match.refined and rotation_std_deg > self.max_rotation_std_deg:
            raise TagNotFound(
                NotFoundReason.UNCERTAIN_POSE,
                f"unrefined pose: predicted rotation standard deviation {rotation_std_deg:.2f} deg > "
                f"{self.max_rotation_std_deg:.2f} deg ({len(match.image_points_px)} points at {rms:.2f} px RMS)",
            )
        corners = apply_homography(match.homography, template_corners_px(self.template_size_px))
        return TagDetection(
            tag2camera=pose.object2camera,
            corners_px=camera.distort_pixels(corners),
            inlier_count=match.inlier_count,
            reprojection_error_px=rms,
            detector=detector,
            match=match,
            ippe_disagreement_deg=pose.ippe_disagreement_deg,
            marker_id=marker_id,
            position_std_mm=position_std_mm,
            rotation_std_deg=rotation_std_deg,
        )
