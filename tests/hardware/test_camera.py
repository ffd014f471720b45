"""Wrist camera: the intrinsics match the rendered projection; tag and chessboard in view."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hardware.sim.camera import project_points
from hardware.sim.cell import ChargingCell
from hardware.sim.config import CellConfig
from hardware.sim.scene import tag_image
from hardware.sim.textures import aruco_marker_side_m
from hardware.transforms import invert, translation
from tests.hardware.helpers import move, waypoint

pytestmark = pytest.mark.sim


def project(cell: ChargingCell, obj2base: np.ndarray, pts_obj: np.ndarray) -> np.ndarray:
    obj2cam = invert(cell.camera2base_true()) @ obj2base
    pts = (obj2cam[:3, :3] @ np.asarray(pts_obj).T).T + obj2cam[:3, 3]
    return project_points(cell.intrinsics, pts)


@pytest.fixture(scope="module")
def board_cell():
    cfg = CellConfig.model_validate({"tag": {"kind": "aruco"}, "chessboard": {"enabled": True}})
    c = ChargingCell(cfg, seed=2)
    yield c
    c.close()


def test_tag_truth_is_consistent_with_the_closed_cover(cell) -> None:
    t = cell.truth()
    np.testing.assert_allclose(t.port2base @ t.tag2port_closed, t.tag2base, atol=1e-6)


def test_textured_tag_is_in_view_from_the_survey_pose(cell) -> None:
    move(cell, waypoint(cell, "survey"), 0.15)
    cell.run(0.2)
    frame = cell.capture()
    assert frame.image_rgb.shape == (480, 640, 3) and frame.image_rgb.dtype == np.uint8
    w, h = cell.config.tag.size_m
    corners = np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], float)
    uv = project(cell, cell.truth().tag2base, corners)
    assert np.all(uv > 40) and np.all(uv[:, 0] < 600) and np.all(uv[:, 1] < 440)
    template = tag_image(cell.config)
    th, tw = template.shape[:2]
    dst = np.array([[0, 0], [tw, 0], [tw, th], [0, th]], np.float32)
    hom = cv2.getPerspectiveTransform(uv.astype(np.float32), dst)
    patch = cv2.warpPerspective(frame.image_rgb, hom, (tw, th)).astype(float).mean(axis=2)
    ref = template.astype(float).mean(axis=2)
    patch, ref = patch - patch.mean(), ref - ref.mean()
    ncc = (patch * ref).sum() / np.sqrt((patch**2).sum() * (ref**2).sum())
    assert ncc > 0.6, ncc  # texture drawn the right way round at the right place


def test_intrinsics_match_rendering_aruco_corners_within_a_pixel(board_cell) -> None:
    cell = board_cell
    move(cell, waypoint(cell, "survey", dz=0.08), 0.15)
    cell.run(0.1)
    image = cell.render(noise=False)
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), params)
    corners, ids, _ = detector.detectMarkers(gray)
    assert ids is not None and ids.ravel().tolist() == [cell.config.tag.aruco_id]
    tg = cell.config.tag
    px = tg.texture_px_per_m
    width_px, height_px = round(tg.size_m[0] * px), round(tg.size_m[1] * px)
    side_px = round(aruco_marker_side_m(tg.size_m, px) * px)
    c0, r0 = (width_px - side_px) // 2 / px, (height_px - side_px) // 2 / px
    s = side_px / px
    marker = np.array([[c0, r0, 0], [c0 + s, r0, 0], [c0 + s, r0 + s, 0], [c0, r0 + s, 0]])
    expected = project(cell, cell.truth().tag2base, marker)
    err = np.linalg.norm(corners[0].reshape(4, 2) - expected, axis=1)
    assert err.max() < 1.0, err


def test_chessboard_in_view_corners_match_projection(board_cell) -> None:
    cell = board_cell
    cb = cell.config.chessboard
    cols, rows = cb.inner_corners
    board2base = cell.scenario.board2base
    centre = board2base @ translation((cols - 1) * cb.square_m / 2, (rows - 1) * cb.square_m / 2)
    view = board2base.copy()
    view[:3, 3] = centre[:3, 3] - 0.19 * board2base[:3, 2]  # 0.19 m in front, board axes
    move(cell, view, 0.15)
    cell.run(0.1)
    gray = cv2.cvtColor(cell.render(noise=False), cv2.COLOR_RGB2GRAY)
    found, pts = cv2.findChessboardCorners(gray, (cols, rows))
    assert found
    pts = cv2.cornerSubPix(gray, pts, (5, 5), (-1, -1),
                           (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 1e-3))
    grid = np.array([[i * cb.square_m, j * cb.square_m, 0] for j in range(rows)
                     for i in range(cols)])
    expected = project(cell, board2base, grid)
    detected = pts.reshape(-1, 2)
    nearest = np.min(np.linalg.norm(detected[:, None, :] - expected[None], axis=2), axis=1)
    assert nearest.max() < 1.0, nearest.max()
