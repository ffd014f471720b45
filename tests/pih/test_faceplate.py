"""The Cranfield faceplate: its boxes leave exactly the holes free, its mesh is the boxes' surface
with outward normals, the settings refuse holes that do not fit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from hardware.sim.pih.config import FaceplateSettings, PegInHoleSettings
from hardware.sim.pih.faceplate import Box, faceplate_boxes, faceplate_mesh, faceplate_obj_text, hole2faceplate

FP = FaceplateSettings()


def inside_any(points: np.ndarray, boxes: list[Box], margin: float = 0.0) -> np.ndarray:
    """Which points (N, 3) lie inside at least one box (shrunk by ``margin``)."""
    hit = np.zeros(len(points), dtype=bool)
    for b in boxes:
        local = (points - b.box2faceplate[:3, 3]) @ b.box2faceplate[:3, :3]
        hit |= np.all(np.abs(local) < np.asarray(b.size_m) / 2 - margin, axis=1)
    return hit


def test_the_holes_are_free_and_the_plate_is_solid():
    boxes = faceplate_boxes(FP)
    rng = np.random.default_rng(0)
    for name, hole in FP.holes.items():
        cx, cy = hole.center_xy_m
        r = hole.size_m / 2 - 0.0002
        # points inside the hole's bore at every depth: free
        u = rng.uniform(-1, 1, (2000, 2))
        if hole.shape == "round":
            u = u[np.hypot(u[:, 0], u[:, 1]) < 1]
        pts = np.column_stack([cx + r * u[:, 0], cy + r * u[:, 1], rng.uniform(-FP.thickness_m, 0, len(u))])
        assert not inside_any(pts, boxes).any(), name
        # in the chamfer: at depth z below the top face the opening is wider by (chamfer - z)
        z = -0.5 * hole.chamfer_m
        ring = hole.size_m / 2 + 0.5 * hole.chamfer_m - 0.0003
        ang = np.linspace(0, 2 * math.pi, 60)
        if hole.shape == "square":
            edge = np.column_stack([cx + ring * np.clip(2 * np.cos(ang), -1, 1),
                                    cy + ring * np.clip(2 * np.sin(ang), -1, 1)])
        else:
            edge = np.column_stack([cx + ring * np.cos(ang), cy + ring * np.sin(ang)])
        assert not inside_any(np.column_stack([edge, np.full(len(edge), z)]), boxes).any(), name
    # solid: the plate between the holes, just below the top face and just above the bottom
    solid = np.array([[0.0, 0.07, -0.001], [0.11, 0.0, -0.019], [-0.11, -0.07, -0.01], [0.0, -0.06, -0.0005]])
    assert inside_any(solid, boxes).all()
    # nothing sticks out of the plate's outline
    outside = np.array([[0.1205, 0.0, -0.01], [0.0, 0.0805, -0.01], [0.0, 0.0, 0.0005], [-0.05, 0.0, -0.0205]])
    assert not inside_any(outside, boxes).any()


def test_the_mesh_is_the_surface_with_outward_normals():
    v, f = faceplate_mesh(FP)
    boxes = faceplate_boxes(FP)
    tri = v[f]
    centre = tri.mean(axis=1)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(n, axis=1)
    keep = area > 1e-10
    n = n[keep] / area[keep, None]
    centre = centre[keep]
    assert not inside_any(centre + 0.0004 * n, boxes).any(), "a normal points into the material"
    assert inside_any(centre - 0.0004 * n, boxes, margin=-1e-7).mean() > 0.98
    # total area: top and bottom (plate minus openings) + sides + bores + chamfers
    total = float(area.sum() / 2)
    lx, ly = FP.size_m
    assert 2 * lx * ly * 0.85 < total < 2 * lx * ly + 2 * (lx + ly) * FP.thickness_m + 0.02


def test_hole_frames_point_into_the_holes():
    for name, hole in FP.holes.items():
        h = hole2faceplate(FP, name)
        assert np.allclose(h[:3, 2], [0, 0, -1]) and np.allclose(h[:2, 3], hole.center_xy_m)
        assert np.isclose(np.linalg.det(h[:3, :3]), 1.0)


def test_the_part_model_file_is_what_the_command_writes():
    from pathlib import Path

    shipped = (Path(__file__).resolve().parents[2] / "missions/assets/cranfield_faceplate.obj").read_text()
    assert shipped == faceplate_obj_text(PegInHoleSettings().faceplate)


def test_holes_that_do_not_fit_are_refused():
    with pytest.raises(ValidationError, match="must stay inside"):
        FaceplateSettings(holes={"round": {"shape": "round", "size_m": 0.043, "chamfer_m": 0.005,
                                           "center_xy_m": (0.1, 0.0)}})
    with pytest.raises(ValidationError, match="overlap"):
        FaceplateSettings(holes={
            "a": {"shape": "square", "size_m": 0.032, "chamfer_m": 0.003, "center_xy_m": (0.0, 0.0)},
            "b": {"shape": "square", "size_m": 0.032, "chamfer_m": 0.003, "center_xy_m": (0.03, 0.0)}})
