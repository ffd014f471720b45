"""Acceptance: 8 consecutive seeds of the EV mission with the default randomization (port
+-10 mm, +-3 deg, cover tilt +-5 deg, sensor noise on): at least 7 successes, each with the
plug seated and the cover open. (The suite runs on every core already, so one job; the README's
campaign figures come from longer campaigns run by hand.)"""

from __future__ import annotations

import json

import pytest

from tests.executive.helpers import chargehand

pytestmark = [pytest.mark.sim, pytest.mark.slow]


def test_eight_seeds_at_least_seven_successes():
    proc = chargehand("campaign", "missions/ev_charging.yaml", "--seeds", "0:8", "--jobs", "1", "--json",
                      timeout=1200)
    report = json.loads(proc.stdout)
    assert report["runs"] == 8
    assert report["succeeded"] >= 7, report["failures_by_state"]
    for row in report["seeds"]:
        if row["exit_code"] == 0:
            assert row["max_insertion_depth_mm"] >= row["socket_depth_mm"] - 1.0
            assert row["cover_angle_deg"] > 80
