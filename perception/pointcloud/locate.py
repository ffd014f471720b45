"""The part locator: the paper's pipeline from one depth image to a verified part pose.

1. depth to points (camera frame), into ``base`` with the camera's calibrated pose, optional
   region-of-interest crop;
2. voxel downsampling (5 mm);
3. table-plane removal (RANSAC; keep what stands on the table side facing the camera);
4. Euclidean clusters;
5. candidates: clusters whose PCA bounding-box volume is within 2/3 of the model's (the
   paper's test); per candidate, the four PCA frames pairing the segment with the model give
   the first guesses ``part2base = seg_pca2base @ flip @ inv(model_pca2part)``;
6. ICP of the segment onto the model from each guess;
7. verification: visible model points (occlusion reasoning on the depth image) against the
   segment by the normal-weighted error of eq. (2); the best hypothesis is refined once more
   by ICP on the cluster's points at a finer resolution and verified again. A pose that does not
   pass raises :class:`PartNotFound` with the step and the numbers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from perception.errors import InvalidInput
from perception.pointcloud.cloud import depth_to_points, estimate_normals, transform_points, voxel_downsample
from perception.pointcloud.model import PartModel
from perception.pointcloud.registration import PCA_FLIPS, icp_scene_to_model, pca_frame
from perception.pointcloud.segment import Plane, euclidean_clusters, fit_plane_ransac
from perception.pointcloud.types import NotFoundCause, PartNotFound
from perception.pointcloud.verify import Verification, normal_weighted_error, visible_model_points

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LocatorSettings:
    """Parameters of the pipeline (metres). The defaults fit a structured-light camera about
    1 m from a table and parts of 0.05-0.5 m."""

    voxel_m: float = 0.005  #: downsampling resolution (the paper: 5 mm)
    refine_voxel_m: float = 0.003  #: resolution of the final ICP on the chosen cluster
    roi_min_m: tuple[float, float, float] | None = None  #: crop box in base (both or none)
    roi_max_m: tuple[float, float, float] | None = None
    plane_threshold_m: float = 0.008  #: RANSAC inlier distance of the table plane
    plane_iterations: int = 200
    min_plane_fraction: float = 0.2  #: the table must hold this share of the points
    above_plane_m: float = 0.008  #: what stands on the table starts this far above the plane
    cluster_tolerance_m: float = 0.012  #: Euclidean clustering distance
    min_cluster_points: int = 30
    max_cluster_points: int = 50000
    max_volume_difference: float = 2.0 / 3.0  #: |V_seg - V_model| / V_model of a candidate
    #: the model axis that points away from the table when the part rests on it (None: any);
    #: hypotheses turned more than ``upright_tolerance_deg`` from it are dropped (a plate with
    #: through holes looks the same upside down but for its chamfers)
    upright_axis: tuple[float, float, float] | None = None
    upright_tolerance_deg: float = 30.0
    icp_distances_m: tuple[float, ...] = (0.03, 0.015, 0.008, 0.005)
    refine_distances_m: tuple[float, ...] = (0.006, 0.004, 0.003)
    occlusion_tolerance_m: float = 0.01
    inlier_m: float = 0.005  #: a point within this of the other cloud is explained
    max_score_m: float = 0.004  #: largest accepted eq. (2) weighted RMS
    min_model_inlier_fraction: float = 0.6
    min_scene_inlier_fraction: float = 0.75
    min_points: int = 500
    seed: int = 0  #: RANSAC draws (deterministic)

    def __post_init__(self) -> None:
        for name in ("voxel_m", "refine_voxel_m", "plane_threshold_m", "cluster_tolerance_m", "inlier_m",
                     "max_score_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidInput(f"{name}: expected > 0 m, got {value!r}")
        if (self.roi_min_m is None) != (self.roi_max_m is None):
            raise InvalidInput("roi_min_m and roi_max_m: give both or neither")


@dataclass(frozen=True)
class PartEstimate:
    """A verified part pose and what it was found from.

    Attributes:
        part2base: the part frame in ``base``, (4, 4), m.
        verification: the final verification figures.
        icp_rms_m: final ICP point-to-plane RMS, m.
        hypothesis: index of the PCA flip that won (0-3), ``candidates`` clusters tried.
        scene_points: the downsampled scene after the crop, (N, 3) in base (for display).
        segment_points: the chosen cluster at the refinement resolution, (M, 3) in base.
        timings_s: wall time of each step, s.
    """

    part2base: FloatArray
    verification: Verification
    icp_rms_m: float
    hypothesis: int
    candidates: int
    scene_points: FloatArray
    segment_points: FloatArray
    timings_s: dict[str, float] = field(default_factory=dict)


class PartLocator:
    """Finds one part (``model``) in depth images. Build once, call :meth:`locate` per image."""

    def __init__(self, model: PartModel, settings: LocatorSettings | None = None) -> None:
        self.model = model
        self.settings = settings or LocatorSettings()
        self._tree = cKDTree(model.points)
        vox = self.settings.voxel_m
        keys = np.floor(model.points / vox).astype(np.int64)
        _, first = np.unique(keys, axis=0, return_index=True)
        self._sparse = np.sort(first)  # one model sample per voxel, for verification

    def locate(self, depth_m: NDArray[np.floating], camera_matrix_px: FloatArray,
               camera2base: FloatArray) -> PartEstimate:
        """The part pose in ``base`` from one depth image (H, W) m with its K (3, 3) and the
        camera's pose (4, 4). Raises PartNotFound (with the step and the numbers). Blocks
        ~0.2-1 s."""
        s = self.settings
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        cam = np.asarray(camera2base, float)
        points = transform_points(depth_to_points(depth_m, camera_matrix_px), cam)
        if s.roi_min_m is not None and s.roi_max_m is not None:
            inside = np.all((points >= s.roi_min_m) & (points <= s.roi_max_m), axis=1)
            points = points[inside]
        if len(points) < s.min_points:
            raise PartNotFound(NotFoundCause.NO_POINTS, f"{len(points)} valid depth points, expected at least "
                                                        f"{s.min_points}")
        timings["points"] = time.perf_counter() - t0
        scene = voxel_downsample(points, s.voxel_m)
        timings["downsample"] = time.perf_counter() - t0
        eye = cam[:3, 3]
        plane = fit_plane_ransac(scene, s.plane_threshold_m, s.plane_iterations, np.random.default_rng(s.seed), eye)
        support = len(plane.inliers) / len(scene)
        if support < s.min_plane_fraction:
            raise PartNotFound(NotFoundCause.NO_PLANE, f"the best plane holds {support:.0%} of the points, expected "
                                                       f"at least {s.min_plane_fraction:.0%}")
        above = scene[plane.signed_distance_m(scene) > s.above_plane_m]
        clusters = euclidean_clusters(above, s.cluster_tolerance_m, s.min_cluster_points, s.max_cluster_points)
        timings["segment"] = time.perf_counter() - t0
        if not clusters:
            raise PartNotFound(NotFoundCause.NO_CLUSTER, f"{len(above)} points above the table form no cluster of "
                                                         f"{s.min_cluster_points}-{s.max_cluster_points} points")
        model_volume = self.model.box_volume_m3
        candidates, volumes = [], []
        for idx in clusters:
            seg_pca, extents = pca_frame(above[idx])
            volume = float(np.prod(np.maximum(extents, s.voxel_m)))
            volumes.append(volume)
            if abs(volume - model_volume) / model_volume < s.max_volume_difference:
                candidates.append((above[idx], seg_pca))
        if not candidates:
            sizes = ", ".join(f"{v * 1e6:.0f}" for v in volumes[:5])
            raise PartNotFound(NotFoundCause.NO_CANDIDATE, f"no cluster of the size of '{self.model.name}' "
                               f"({model_volume * 1e6:.0f} cm^3 PCA box): clusters {sizes} cm^3")
        best: tuple[Verification, FloatArray, int, FloatArray] | None = None
        tried = 0
        for seg, seg_pca in candidates:
            normals = estimate_normals(seg, eye)
            for k, flip in enumerate(PCA_FLIPS):
                guess = seg_pca @ _pose(flip) @ np.linalg.inv(self.model.pca2part)
                if not self._upright(guess, plane.normal):
                    continue
                tried += 1
                fit = icp_scene_to_model(seg, self.model.points, self.model.normals, guess, s.icp_distances_m,
                                         model_tree=self._tree)
                if not self._upright(fit.part2scene, plane.normal):
                    continue
                check = self._verify(fit.part2scene, seg, normals, depth_m, camera_matrix_px, cam, plane)
                if best is None or check.score_m < best[0].score_m:
                    best = (check, fit.part2scene, k, seg)
        if best is None:
            raise PartNotFound(NotFoundCause.NO_CANDIDATE, f"{len(candidates)} cluster(s) of the right size, but no "
                               f"hypothesis rests upright on the table ({tried} aligned)")
        timings["hypotheses"] = time.perf_counter() - t0
        _, pose, k, seg = best
        margin = 2 * s.voxel_m
        box = np.all((points > seg.min(axis=0) - margin) & (points < seg.max(axis=0) + margin), axis=1)
        local = points[box]
        near = cKDTree(seg).query(local, distance_upper_bound=margin)[0] < np.inf
        near &= plane.signed_distance_m(local) > s.above_plane_m
        fine = voxel_downsample(local[near], s.refine_voxel_m)
        fit = icp_scene_to_model(fine, self.model.points, self.model.normals, pose, s.refine_distances_m,
                                 model_tree=self._tree)
        check = self._verify(fit.part2scene, fine, estimate_normals(fine, eye), depth_m, camera_matrix_px, cam, plane)
        timings["refine"] = time.perf_counter() - t0
        if (check.score_m > s.max_score_m or check.model_inlier_fraction < s.min_model_inlier_fraction
                or check.scene_inlier_fraction < s.min_scene_inlier_fraction):
            raise PartNotFound(NotFoundCause.VERIFICATION, (
                f"best of {tried} hypotheses: eq. (2) error {check.score_m * 1000:.2f} mm (max "
                f"{s.max_score_m * 1000:.2f}), model points explained {check.model_inlier_fraction:.0%} (min "
                f"{s.min_model_inlier_fraction:.0%}), segment points explained {check.scene_inlier_fraction:.0%} "
                f"(min {s.min_scene_inlier_fraction:.0%})"))
        return PartEstimate(fit.part2scene, check, fit.rms_m, k, len(candidates), scene, fine, timings)

    def _upright(self, part2base: FloatArray, table_normal: FloatArray) -> bool:
        s = self.settings
        if s.upright_axis is None:
            return True
        axis = part2base[:3, :3] @ np.asarray(s.upright_axis, float)
        cos = float(axis @ table_normal) / float(np.linalg.norm(axis))
        return cos >= np.cos(np.radians(s.upright_tolerance_deg))

    def _verify(self, part2base: FloatArray, seg: FloatArray, seg_normals: FloatArray, depth_m: NDArray[np.floating],
                camera_matrix_px: FloatArray, camera2base: FloatArray, plane: Plane) -> Verification:
        """Eq. (2) over the model points the camera sees under ``part2base`` and that the plane
        removal left in (not within ``above_plane_m`` of the table)."""
        s = self.settings
        part2cam = np.linalg.inv(camera2base) @ part2base
        pts = self.model.points[self._sparse]
        nrm = self.model.normals[self._sparse]
        pts_cam = transform_points(pts, part2cam)
        nrm_cam = nrm @ part2cam[:3, :3].T
        seen = visible_model_points(pts_cam, nrm_cam, depth_m, camera_matrix_px, s.occlusion_tolerance_m)
        seen &= plane.signed_distance_m(transform_points(pts, part2base)) > s.above_plane_m + s.inlier_m / 2
        pts_base = transform_points(pts[seen], part2base)
        nrm_base = nrm[seen] @ part2base[:3, :3].T
        return normal_weighted_error(pts_base, nrm_base, seg, seg_normals, s.inlier_m, 2 * s.cluster_tolerance_m)


def _pose(rot: FloatArray) -> FloatArray:
    out = np.eye(4)
    out[:3, :3] = rot
    return out
