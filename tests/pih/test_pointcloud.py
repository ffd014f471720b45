"""The point-cloud pipeline: each step on synthetic data with a known answer, the part not found
for the right reason, the OBJ reader's errors, and the faceplate found in the simulated cell."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hardware.transforms import invert
from perception.errors import FileFormatError
from perception.pointcloud import LocatorSettings, NotFoundCause, PartLocator, PartNotFound, load_obj_mesh
from perception.pointcloud.cloud import depth_to_points, estimate_normals, voxel_downsample
from perception.pointcloud.registration import icp_scene_to_model, pca_frame
from perception.pointcloud.segment import euclidean_clusters, fit_plane_ransac
from perception.pointcloud.verify import normal_weighted_error
from tests.pih.conftest import pih_config


def test_depth_to_points_back_projects_with_k():
    k = np.array([[500.0, 0, 4.0], [0, 500.0, 3.0], [0, 0, 1]])
    depth = np.full((7, 9), 2.0)
    depth[0, 0] = np.nan
    pts = depth_to_points(depth, k)
    assert len(pts) == 62
    assert np.allclose(pts[:, 0].max(), (8 - 4) * 2 / 500) and np.allclose(pts[:, 1].min(), (0 - 3) * 2 / 500)
    centre = pts[np.all(np.isclose(pts[:, :2], 0.0), axis=1)]
    assert np.allclose(centre, [[0, 0, 2.0]])


def test_voxel_downsample_keeps_one_centroid_per_voxel():
    pts = np.array([[0.001, 0.001, 0.001], [0.003, 0.003, 0.003], [0.011, 0.0, 0.0]])
    out = voxel_downsample(pts, 0.005)
    assert len(out) == 2
    assert np.allclose(sorted(out[:, 0]), [0.002, 0.011])


def test_ransac_finds_the_table_under_clutter():
    rng = np.random.default_rng(1)
    table = np.column_stack([rng.uniform(-0.5, 0.5, (3000, 2)), rng.normal(0.0, 0.001, 3000)])
    clutter = rng.uniform([-0.2, -0.2, 0.02], [0.2, 0.2, 0.2], (800, 3))
    plane = fit_plane_ransac(np.vstack([table, clutter]), 0.005, 100, rng, toward=np.array([0, 0, 1.0]))
    assert abs(plane.normal[2]) > 0.999 and plane.normal[2] > 0 and abs(plane.offset_m) < 0.001
    assert 2950 < len(plane.inliers) < 3100


def test_euclidean_clusters_split_separate_objects():
    grid = np.stack(np.meshgrid(*[np.arange(0, 0.05, 0.005)] * 3), axis=-1).reshape(-1, 3)  # 1000 points
    a, b = grid, grid[:500] + np.array([0.2, 0, 0])
    speck = np.array([[1.0, 1.0, 1.0]])
    groups = euclidean_clusters(np.vstack([a, b, speck]), 0.012, 10, 10000)
    assert [len(g) for g in groups] == [1000, 500]
    assert set(groups[1]) == set(range(1000, 1500))


def test_pca_frame_extents_of_a_box():
    rng = np.random.default_rng(3)
    pts = rng.uniform([-0.12, -0.08, -0.01], [0.12, 0.08, 0.01], (5000, 3))
    rot = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    frame, extents = pca_frame(pts @ rot.T + [0.5, 0.1, 0.0])
    assert np.allclose(extents, [0.24, 0.16, 0.02], atol=0.006)
    assert abs(abs(frame[:3, 0] @ rot[:, 0]) - 1) < 1e-3 and np.allclose(frame[:3, 3], [0.5, 0.1, 0.0], atol=0.002)


def test_icp_recovers_a_known_pose(faceplate_model):
    rng = np.random.default_rng(4)
    m = faceplate_model
    top = m.points[(m.normals[:, 2] > 0.5) | (np.abs(m.normals[:, 2]) < 0.5)]
    truth = np.eye(4)
    truth[:3, :3] = Rotation.from_euler("xyz", [0.5, -0.3, 12.0], degrees=True).as_matrix()
    truth[:3, 3] = [0.45, 0.1, 0.02]
    scene = voxel_downsample(top @ truth[:3, :3].T + truth[:3, 3] + rng.normal(0, 0.0008, top.shape), 0.003)
    guess = truth.copy()
    guess[:3, :3] = Rotation.from_euler("z", 3.0, degrees=True).as_matrix() @ guess[:3, :3]
    guess[:3, 3] += [0.006, -0.004, 0.002]
    fit = icp_scene_to_model(scene, m.points, m.normals, guess)
    err = invert(truth) @ fit.part2scene
    assert np.linalg.norm(err[:3, 3]) < 0.0003 and Rotation.from_matrix(err[:3, :3]).magnitude() < math.radians(0.05)


def test_the_normal_weighted_error_prefers_the_right_pose():
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-0.1, 0.1, (2000, 2)), np.zeros(2000)])
    normals = np.tile([0, 0, 1.0], (2000, 1))
    right = normal_weighted_error(pts, normals, pts + rng.normal(0, 0.0005, pts.shape), normals, 0.005, 0.02)
    tilted = Rotation.from_euler("x", 30, degrees=True).as_matrix()
    wrong = normal_weighted_error(pts @ tilted.T, normals @ tilted.T, pts, normals, 0.005, 0.02)
    assert right.score_m < 0.001 < wrong.score_m and right.model_inlier_fraction > 0.99


def test_normals_face_the_viewpoint():
    rng = np.random.default_rng(6)
    pts = np.column_stack([rng.uniform(-0.1, 0.1, (500, 2)), np.zeros(500)])
    n = estimate_normals(pts, np.array([0.0, 0.0, -1.0]))
    assert np.all(n[:, 2] < -0.99)


def test_the_part_is_not_found_for_a_reason(faceplate_model):
    k = np.array([[570.0, 0, 319.5], [0, 570.0, 239.5], [0, 0, 1]])
    cam = np.eye(4)
    cam[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down from 1 m
    cam[2, 3] = 1.0
    locator = PartLocator(faceplate_model, LocatorSettings(upright_axis=(0, 0, 1)))
    with pytest.raises(PartNotFound) as info:
        locator.locate(np.full((480, 640), np.nan), k, cam)
    assert info.value.cause is NotFoundCause.NO_POINTS
    with pytest.raises(PartNotFound) as info:  # an empty table
        locator.locate(np.full((480, 640), 1.0), k, cam)
    assert info.value.cause is NotFoundCause.NO_CLUSTER
    depth = np.full((480, 640), 1.0)
    depth[200:260, 300:340] = 0.95  # a 5 cm block: not the faceplate's size
    with pytest.raises(PartNotFound) as info:
        locator.locate(depth, k, cam)
    assert info.value.cause is NotFoundCause.NO_CANDIDATE and "cm^3" in str(info.value)


@pytest.mark.parametrize(("text", "message"), [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ":4: face: vertex index out of range"),
    ("v 0 0 0\nv 1 x 0\n", ":2: vertex: expected three numbers"),
    ("v 0 0 nan\n", ":1: vertex: expected finite numbers"),
    ("# nothing\n", "expected triangles"),
])
def test_obj_errors_name_the_line(tmp_path, text, message):
    path = tmp_path / "m.obj"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=message):
        load_obj_mesh(path)


@pytest.mark.sim
def test_the_faceplate_is_found_within_2_mm_and_1_deg_in_the_cell(faceplate_model):
    from hardware.sim.pih.cell import PegInHoleCell

    locator = PartLocator(faceplate_model, LocatorSettings(upright_axis=(0, 0, 1)))
    for seed in (11, 12):
        with PegInHoleCell(pih_config(), seed=seed) as cell:
            frame = cell.robot.capture_depth()
            assert 0.85 < frame.valid_fraction < 0.995  # dropouts
            est = locator.locate(frame.depth_m, frame.intrinsics.camera_matrix, frame.camera2base)
            err = invert(cell.scenario.faceplate2base) @ est.part2base
            assert np.linalg.norm(err[:3, 3]) < 0.002, seed
            assert math.degrees(Rotation.from_matrix(err[:3, :3]).magnitude()) < 1.0, seed
