"""``chargehand campaign``: many seeds, one report, checked before any run."""

from __future__ import annotations

import json

import pytest

from executive.cli.campaign_cmd import parse_seeds, wilson_interval
from executive.errors import ChargehandError
from tests.executive.helpers import chargehand


def test_campaign_on_the_mock_reports_every_seed():
    proc = chargehand("campaign", "missions/mock_demo.yaml", "--seeds", "0:4", "--jobs", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["runs"] == 4 and report["succeeded"] == 4 and [r["seed"] for r in report["seeds"]] == [0, 1, 2, 3]
    assert report["wilson95"][0] > 0.4


def test_campaign_counts_failures_by_state():
    proc = chargehand("campaign", "missions/mock_demo.yaml", "--seeds", "0,1", "--jobs", "1",
                      "--set", "hold.params.max_force_n=0.01")
    assert proc.returncode == 1
    assert "0 of 2 succeeded" in proc.stdout and "2 x hold" in proc.stdout


def test_campaign_checks_the_mission_before_any_run():
    proc = chargehand("campaign", "missions/mock_demo.yaml", "--set", "hold.params.max_force_n=-1")
    assert proc.returncode == 2 and "nothing was run" in proc.stderr and "seed" not in proc.stdout


@pytest.mark.parametrize("text, seeds", [("0:3", [0, 1, 2]), ("5", [5]), ("3,9", [3, 9])])
def test_seed_ranges(text: str, seeds: list[int]):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["a:b", "4:4", ""])
def test_bad_seed_ranges(text: str):
    with pytest.raises(ChargehandError, match="--seeds"):
        parse_seeds(text)


def test_wilson_interval():
    low, high = wilson_interval(19, 20)
    assert low == pytest.approx(0.764, abs=1e-3) and high == pytest.approx(0.991, abs=1e-3)
