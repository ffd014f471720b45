"""Cover opening on the real simulation: guarded touch, L-shaped slide, bistable detent."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.interface import MotionStatus
from tests.hardware.helpers import at_port, move, tcp_in_port, waypoint

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def opening(cell):
    """Run: slide without contact (10 mm in front of the cover), then the real sequence
    (approach, guarded touch, press, slide 40 mm right, retract). Records the numbers."""
    rec = {}
    move(cell, waypoint(cell, "approach"), 0.15)
    move(cell, waypoint(cell, "approach", dz=0.02))  # 10 mm in front of the cover face
    move(cell, waypoint(cell, "slide_end", dz=-0.0104), 0.02)
    rec["angle_no_contact_deg"] = cell.truth().cover_angle_deg
    move(cell, waypoint(cell, "approach"), 0.1)
    cell.run(0.2)
    cell.robot.zero_ft()
    rec["force_before_touch_n"] = float(np.linalg.norm(cell.robot.state().wrench_tcp[:3]))
    status, peak = move(cell, waypoint(cell, "touch"), 0.02, guard_n=5.0)
    rec["touch_status"] = status
    rec["touch_force_n"] = float(np.linalg.norm(cell.robot.state().wrench_tcp[:3]))
    rec["touch_fz_n"] = float(cell.robot.state().wrench_tcp[2])
    rec["touch_z_m"] = float(tcp_in_port(cell)[2])
    rec["cover_contact_n"] = cell.truth().cover_contact_n
    rec["angle_after_touch_deg"] = cell.truth().cover_angle_deg
    x, y, z = tcp_in_port(cell)
    move(cell, at_port(cell, x, y, z + 0.0004), 0.005)  # press 0.4 mm more: ~15 N
    cell.run(0.1)
    rec["press_fz_n"] = float(cell.robot.state().wrench_tcp[2])
    status, peak = move(cell, at_port(cell, x + 0.04, y, z + 0.0004), 0.02)  # slide right
    rec["slide_status"] = status
    rec["angle_after_slide_deg"] = cell.truth().cover_angle_deg
    rec["slide_peak_fx_n"] = float(peak[0])
    move(cell, waypoint(cell, "retract"), 0.05)
    cell.run(0.5)
    rec["angle_open_deg"] = cell.truth().cover_angle_deg
    cell.run(1.0)
    rec["angle_open_later_deg"] = cell.truth().cover_angle_deg
    return rec


def test_slide_without_contact_does_not_open(opening) -> None:
    assert abs(opening["angle_no_contact_deg"]) < 0.5


def test_guarded_move_stops_on_cover_contact(opening) -> None:
    # free motion reads ~0 after zeroing; the guarded move ends STOPPED with |F| past 5 N,
    # pushing forward (Fz < 0), with the tip at the cover face (4.5 mm in front of the port)
    assert opening["force_before_touch_n"] < 1.0
    assert opening["touch_status"] is MotionStatus.STOPPED
    assert 5.0 < opening["touch_force_n"] < 20.0
    assert opening["touch_fz_n"] < -5.0
    assert -0.0050 < opening["touch_z_m"] < -0.0030
    assert opening["cover_contact_n"] > 3.0
    assert opening["angle_after_touch_deg"] < 1.0


def test_touch_and_slide_opens_cover_past_80_degrees(opening) -> None:
    assert opening["press_fz_n"] < -8.0
    assert opening["slide_status"] is MotionStatus.DONE
    assert opening["angle_after_slide_deg"] > 35.0  # dragged past the 30 deg over-centre
    assert opening["slide_peak_fx_n"] > 3.0  # friction drag on the plug tip
    assert opening["angle_open_deg"] > 80.0


def test_open_cover_stays_open_and_frees_the_socket(cell, opening) -> None:
    assert opening["angle_open_later_deg"] > 80.0
    move(cell, waypoint(cell, "pre_insert"), 0.1)
    cell.robot.zero_ft()
    status, peak = move(cell, waypoint(cell, "inserted"), 0.02)
    truth = cell.truth()
    assert status is MotionStatus.DONE
    assert truth.insertion_depth_m > cell.config.socket.depth_m - 0.001
    assert truth.seated
    assert peak[2] < 100.0
