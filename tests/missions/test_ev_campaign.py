"""Acceptance: 4 consecutive seeds of the EV mission with the default randomization (port
+-10 mm, +-3 deg, cover tilt +-5 deg, sensor noise on): all 4 succeed, each with the
plug seated and the cover open. (The suite runs on every core already, so one job; the README's
campaign figures come from longer campaigns run by hand.)"""

from __future__ import annotations

import json

import pytest

from tests.executive.helpers import chargehand

pytestmark = [pytest.mark.sim, pytest.mark.slow]


def test_four_seeds_all_succeed():
    proc = chargehand("campaign", "missions/ev_charging.yaml", "--seeds", "0:4", "--jobs", "1", "--json",
                      timeout=1200)
    report = json.loads(proc.stdout)
    assert report["runs"] == 4
    assert report["succeeded"] == 4, report["failures_by_state"]
    for row in report["seeds"]:
        if row["exit_code"] == 0:
            assert row["max_insertion_depth_mm"] >= row["socket_depth_mm"] - 1.0
            assert row["cover_angle_deg"] > 80
