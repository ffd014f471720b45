"""The simulated peg-in-hole table: its home posture, metric depth with noise and dropouts, the
grasp error, the contact physics of the round hole, and seeded determinism."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.interface import MotionStatus, SafetyLimits
from hardware.sim.pih.cell import PegInHoleCell
from hardware.sim.pih.config import DepthCameraSettings
from hardware.sim.pih.depth import add_sensor_effects, camera2base_look_at
from hardware.transforms import invert, translation
from tests.pih.conftest import pih_config

pytestmark = pytest.mark.sim
DT = 0.008


@pytest.fixture(scope="module")
def cell():
    c = PegInHoleCell(pih_config(), seed=21, limits=SafetyLimits(max_force_n=100.0))
    yield c
    c.close()


def test_home_holds_the_peg_down_out_of_the_cameras_view(cell):
    tcp = cell.robot.state().tcp2base
    assert np.allclose(tcp[:3, 3], [0.25, -0.30, 0.35], atol=0.002)
    assert tcp[2, 2] < -0.999  # the peg points down
    assert np.allclose(cell.robot.tcp2flange[:3, 3], [0, 0, 0.2])


def test_depth_is_metric_with_noise_and_dropouts(cell):
    frame = cell.robot.capture_depth()
    k = frame.intrinsics.camera_matrix
    cam = cell.camera2base_true
    # pixels whose ray meets the table far from the plate and the arm: compare with the geometry
    checked = 0
    for u, v in ((60, 420), (600, 420), (320, 470), (580, 300)):
        ray = np.linalg.solve(k, [u, v, 1.0])
        ray_base = cam[:3, :3] @ ray
        z = -cam[2, 3] / ray_base[2]  # optical-axis distance to the plane z = 0
        measured = float(frame.depth_m[v, u])
        if np.isfinite(measured):
            checked += 1
            assert abs(measured - z) < 0.01, (u, v, measured, z)
    assert checked >= 3
    assert 0.85 < frame.valid_fraction < 0.995


def test_sensor_effects_follow_the_noise_model():
    s = DepthCameraSettings(dropout_fraction=0.05, edge_dropout_probability=1.0)
    clean = np.full((200, 200), 0.8, np.float32)
    clean[:, 100:] = 1.0  # an edge
    out = add_sensor_effects(clean, s, 1.0, np.random.default_rng(0))
    flat = out[:, :90]
    std = float(np.nanstd(flat - 0.8))
    expected = s.noise_const_m + s.noise_quad_m_per_m2 * 0.16
    assert abs(std - expected) / expected < 0.1
    assert 0.04 < np.isnan(flat).mean() < 0.06
    assert np.isnan(out[:, 99]).all()  # the near side of the jump is shadowed
    down = camera2base_look_at((0.5, 0.0, 1.0), (0.5, 0.0, 0.0))
    assert np.allclose(down[:3, 2], [0, 0, -1])


def test_the_grasp_error_moves_the_true_tip(cell):
    truth = cell.truth()
    nominal = cell.robot.state().tcp2base
    offset = invert(nominal) @ truth.tcp_true2base
    g = cell.scenario.grasp2mount
    assert 0.0001 < np.linalg.norm(g[:3, 3]) < 0.0018 and np.linalg.norm(offset[:3, 3]) > 0.0001
    half = cell.config.peg_in_hole.peg.length_m / 2
    expected = translation(z_m=-half) @ g @ translation(z_m=half)
    assert np.allclose(offset[:3, 3], expected[:3, 3], atol=0.0004)  # + the mount's sag


def test_the_chamfer_guides_an_offset_peg_in_and_the_table_is_the_bottom():
    with PegInHoleCell(pih_config(randomized=False), seed=0, limits=SafetyLimits(max_force_n=100.0)) as cell:
        hole = cell.holes2base()["round"]
        robot = cell.robot
        robot.move_linear(hole @ translation(0.002, 0.0, -0.03), 0.1, 0.5)
        assert cell.run_until_settled(20.0, DT) is MotionStatus.DONE
        robot.zero_ft()
        robot.move_linear(hole @ translation(0.002, 0.0, 0.0195), 0.01, 0.5)
        peak = 0.0
        while robot.state().motion is MotionStatus.MOVING:
            cell.step(DT)
            peak = max(peak, float(np.linalg.norm(robot.state().wrench_tcp[:3])))
        truth = cell.truth()
        assert truth.seated and truth.lateral_offset_m < 0.0005  # centred by the 0.3 mm clearance
        assert 5.0 < peak < 40.0
        robot.move_linear(hole @ translation(0.0, 0.0, 0.023), 0.005, 0.5, stop_on_force_n=15.0)
        assert cell.run_until_settled(20.0, DT) is MotionStatus.STOPPED  # the table stops it
        assert cell.truth().insertion_depth_m < 0.0205


def test_same_seed_same_scene_other_seed_other_scene():
    a = PegInHoleCell(pih_config(), seed=5)
    b = PegInHoleCell(pih_config(), seed=5)
    c = PegInHoleCell(pih_config(), seed=6)
    try:
        assert np.array_equal(a.scenario.faceplate2base, b.scenario.faceplate2base)
        assert np.array_equal(a.capture_depth().depth_m, b.capture_depth().depth_m, equal_nan=True)
        for _ in range(20):
            a.step(DT)
            b.step(DT)
        assert np.array_equal(a.robot.state().wrench_tcp, b.robot.state().wrench_tcp)
        d = np.linalg.norm(a.scenario.faceplate2base[:2, 3] - c.scenario.faceplate2base[:2, 3])
        assert d > 0.001
    finally:
        a.close()
        b.close()
        c.close()
