"""Field conditions of the simulated cell (``robot.settings.sim.field``): off by default, the
``field`` preset fills every one, each acts as documented, and the EV mission still succeeds
under the preset on seed 0."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from hardware.sim.config import CellConfig
from hardware.sim.field import FIELD_PRESET, FieldEffects, FieldSettings
from hardware.transforms import pose_error
from tests.executive.helpers import chargehand

K = np.array([[600.0, 0.0, 319.5], [0.0, 600.0, 239.5], [0.0, 0.0, 1.0]])


def test_everything_is_off_by_default():
    settings = CellConfig().field
    assert not settings.any_on
    effects = FieldEffects(settings, 3, (640, 480), K)
    image = np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    assert np.array_equal(effects.image(image, (500.0, 0.0)), image)
    wrench = np.arange(6.0)
    assert np.array_equal(effects.wrench(wrench, 100.0), wrench)


def test_the_preset_fills_every_condition_and_explicit_values_win():
    s = FieldSettings(preset="field", exposure_rel=0.1)
    assert s.any_on and s.exposure_rel == 0.1
    assert all(getattr(s, k) == v for k, v in FIELD_PRESET.items() if k != "exposure_rel")
    with pytest.raises(ValueError, match="motion_blur_s"):
        FieldSettings(motion_blur_s=-1)


def test_distortion_moves_image_points_where_opencv_projects_them():
    dist = np.array(FIELD_PRESET["dist_coeffs"])
    effects = FieldEffects(FieldSettings(dist_coeffs=tuple(dist)), 0, (640, 480), K)
    point = np.array([[0.12, -0.09, 0.3]])  # camera frame, m: towards a corner, where distortion is large
    pinhole = (K @ point[0])[:2] / point[0, 2]
    image = np.zeros((480, 640, 3), np.uint8)
    cv2.circle(image, (int(round(pinhole[0])), int(round(pinhole[1]))), 3, (255, 255, 255), -1)
    out = effects.image(image, (0.0, 0.0))[:, :, 0].astype(float)
    v, u = np.nonzero(out > 60)
    centroid = np.array([np.average(u, weights=out[v, u]), np.average(v, weights=out[v, u])])
    expected = cv2.projectPoints(point, np.zeros(3), np.zeros(3), K, dist)[0].reshape(2)
    assert np.linalg.norm(expected - pinhole) > 5  # the distortion is there
    assert np.linalg.norm(centroid - expected) < 1.0


def test_motion_blur_and_exposure_change_frames_and_drift_grows_with_time():
    s = FieldSettings(motion_blur_s=0.01, exposure_rel=0.3, ft_drift_n_per_s=0.05)
    effects = FieldEffects(s, 5, (640, 480), K)
    image = np.zeros((480, 640, 3), np.uint8)
    image[:, 320:] = 200
    out = effects.image(image, (1000.0, 0.0))  # 10 px of blur across the edge
    assert 0 < out[240, 318, 0] < out[240, 330, 0]
    wrench = np.zeros(6)
    drift = effects.wrench(wrench, 10.0)[:3]
    assert np.all(np.abs(drift) <= 0.5 + 1e-12) and np.any(drift != 0)
    assert np.allclose(effects.wrench(wrench, 20.0)[:3], 2 * drift)


@pytest.mark.sim
def test_the_cell_under_the_preset_reports_its_distortion_and_moves_its_mount_and_port():
    from hardware.sim import ChargingCell
    from hardware.sim.randomize import make_scenario, pose_from_settings

    cfg = CellConfig.model_validate({"field": {"preset": "field"}})
    with ChargingCell(cfg, seed=4) as cell:
        assert np.allclose(cell.robot.intrinsics.dist_coeffs, FIELD_PRESET["dist_coeffs"])
        truth = cell.truth()
        error_m, error_rad = pose_error(truth.camera2flange, pose_from_settings(cfg.camera.camera2flange))
        assert 0 < error_m <= math.sqrt(3) * 1e-3 + 1e-9 and 0 < error_rad <= math.radians(0.5) * math.sqrt(3)
        offset = truth.port2base[:3, 3] - np.asarray(cfg.port.position_m)
        assert np.all(np.abs(offset) <= 0.030 + 1e-9)
        assert not np.allclose(truth.port2base, make_scenario(CellConfig(), 4).port2base)


@pytest.mark.sim
def test_the_ev_mission_succeeds_under_the_field_preset_on_seed_0():
    proc = chargehand("run", "missions/ev_charging.yaml", "--no-rrd", "--quiet", "--preset", "field")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr
