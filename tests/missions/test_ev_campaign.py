"""Acceptance: 20 consecutive seeds of the EV mission with the default randomization (port
+-10 mm, +-3 deg, cover tilt +-5 deg, sensor noise on): at least 19 successes."""

from __future__ import annotations

import json

import pytest

from tests.executive.helpers import chargehand

pytestmark = [pytest.mark.sim, pytest.mark.slow]


def test_twenty_seeds_at_least_nineteen_successes():
    proc = chargehand("campaign", "missions/ev_charging.yaml", "--seeds", "0:20", "--jobs", "2", "--json",
                      timeout=1200)
    report = json.loads(proc.stdout)
    assert report["runs"] == 20
    assert report["succeeded"] >= 19, report["failures_by_state"]
    for row in report["seeds"]:
        if row["exit_code"] == 0:
            assert row["max_insertion_depth_mm"] >= row["socket_depth_mm"] - 1.0
            assert row["cover_angle_deg"] > 80
