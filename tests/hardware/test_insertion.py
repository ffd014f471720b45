"""Plug insertion on the real simulation: aligned insertion seats, a 3 mm offset jams."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.interface import MotionStatus
from tests.hardware.helpers import move, waypoint

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def runs(cell):
    cell.set_cover_angle_deg(105.0)  # open
    rec = {}
    move(cell, waypoint(cell, "pre_insert"), 0.15)
    cell.run(0.2)
    cell.robot.zero_ft()
    status, peak = move(cell, waypoint(cell, "inserted"), 0.02)
    cell.run(0.2)
    t = cell.truth()
    rec["aligned"] = dict(status=status, peak=peak, depth=t.insertion_depth_m, seated=t.seated)
    move(cell, waypoint(cell, "pre_insert"), 0.05)
    move(cell, waypoint(cell, "pre_insert", dx=0.003), 0.05)
    cell.run(0.2)
    cell.robot.zero_ft()
    status, peak = move(cell, waypoint(cell, "inserted", dx=0.003), 0.02, guard_n=60.0)
    cell.run(0.1)
    t = cell.truth()
    st = cell.robot.state()
    rec["offset"] = dict(status=status, peak=peak, depth=t.insertion_depth_m, seated=t.seated,
                         wrench=st.wrench_tcp, mount=t.mount_deflection)
    return rec


def test_aligned_insertion_reaches_full_depth_below_100_n(cell, runs) -> None:
    r = runs["aligned"]
    assert r["status"] is MotionStatus.DONE
    assert r["depth"] > cell.config.socket.depth_m - 0.0005
    assert r["seated"]
    assert r["peak"][2] < 100.0
    assert max(r["peak"][0], r["peak"][1]) < 10.0  # within the paper's +-10 N band


def test_three_mm_offset_jams(cell, runs) -> None:
    r = runs["offset"]
    assert r["status"] is MotionStatus.STOPPED  # the 60 N force guard ended the push
    assert r["depth"] < 0.005  # stuck on the entry, far from the 25 mm seat
    assert not r["seated"]
    lateral_peak = max(r["peak"][0], r["peak"][1])
    assert lateral_peak > 2.0 and lateral_peak > 2 * max(runs["aligned"]["peak"][:2])
    assert r["wrench"][2] < -50.0


def test_mount_axial_stiffness_matches_config(cell, runs) -> None:
    # while jammed the measured axial force equals the axial spring times its compression
    r = runs["offset"]
    spring_n = cell.config.mount.axial_stiffness_npm * -r["mount"][2]
    assert spring_n == pytest.approx(-r["wrench"][2], rel=0.06)
    assert np.all(np.isfinite(r["wrench"]))
