"""``chargehand campaign``: many seeds, one report, checked before any run."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from executive.campaign.results import is_safe, percentiles
from executive.campaign.trials import RandomRange, parse_randomize
from executive.cli.campaign_cmd import parse_seeds, wilson_interval
from executive.errors import ChargehandError
from tests.executive.helpers import REPO, chargehand, rrd_verify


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


def _rows(path: Path) -> list[dict[str, str]]:
    with (path / "trials.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_campaign_into_a_folder_resumes_and_keeps_the_failed_recordings(tmp_path: Path):
    out = tmp_path / "c"
    args = ("campaign", "missions/mock_demo.yaml", "--jobs", "1", "-o", str(out),
            "--randomize", "hold.params.max_force_n=0.05:20", "--randomize", "hold.params.duration_s=0:1")
    first = chargehand(*args, "--seeds", "0:2")
    assert first.returncode in (0, 1), first.stderr
    rows = _rows(out)
    assert [int(r["seed"]) for r in rows] == [0, 1] or sorted(int(r["seed"]) for r in rows) == [0, 1]
    for r in rows:  # each trial's draw, from its seed
        assert 0.05 <= float(r["hold.params.max_force_n"]) <= 20 and r["hold.params.duration_s"] in ("0", "1")
        assert RandomRange("hold.params.max_force_n", 0.05, 20).draw(int(r["seed"])) == float(
            r["hold.params.max_force_n"])
    second = chargehand(*args, "--seeds", "0:4", "--json")
    assert second.returncode in (0, 1), second.stderr
    rows = _rows(out)
    assert sorted(int(r["seed"]) for r in rows) == [0, 1, 2, 3]  # 0 and 1 were not run again
    report = json.loads(second.stdout)
    summary = json.loads((out / "summary.json").read_text())
    assert report["runs"] == summary["runs"] == 4 and summary["asked"] == 4
    low, high = summary["wilson95"]
    assert low <= summary["success_rate"] <= high
    assert set(summary["trial_wall_time_s"]) == {"p50", "p90", "p99"}
    failed = {int(r["seed"]) for r in rows if r["exit_code"] != "0"}
    kept = {int(p.stem.split("seed")[1]) for p in (out / "rrd").glob("*.rrd")}
    assert kept == failed  # the recording of every failed trial, none of the others
    if failed:
        assert sum(summary["failures_by_state"].values()) == len(failed)
        assert rrd_verify(next((out / "rrd").glob("*.rrd"))).returncode == 0
    other = chargehand(*args[:-2], "--seeds", "0:4")  # another configuration into the same folder
    assert other.returncode == 2 and "another configuration" in other.stderr


def test_campaign_reports_safe_endings_per_fault(tmp_path: Path):
    proc = chargehand("campaign", "missions/mock_demo.yaml", "--seeds", "0:2", "--jobs", "1", "--json",
                      "--faults", "skill_raises:state=hold,after_s=0.2")
    assert proc.returncode == 1, proc.stderr
    report = json.loads(proc.stdout)
    assert report["faults"] == {"skill_raises:state=hold,after_s=0.2": {"trials": 2, "safe": 2,
                                                                               "succeeded": 0}}
    assert all("InjectedFault" in r["failure"] for r in report["seeds"])


@pytest.mark.parametrize("extra, message", [
    (("--randomize", "hold.params.nope=1:2"), "unknown parameter 'nope'"),
    (("--randomize", "hold.params.max_force_n=5:1"), "expected finite LOW < HIGH"),
    (("--randomize", "hold.params.max_force_n=-5:1"), "--randomize hold.params.max_force_n=-5:1"),
    (("--randomize", "nostate.x=1:2"), "neither a top-level section"),
    (("--faults", "camera_blackout"), "works on the sim backend"),
])
def test_campaign_refuses_bad_ranges_and_faults_before_any_run(extra: tuple[str, ...], message: str):
    proc = chargehand("campaign", "missions/mock_demo.yaml", "--seeds", "0:2", *extra)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert "seed" not in proc.stdout and "Traceback" not in proc.stderr


def test_random_draws_depend_on_seed_and_key_only():
    ranges = parse_randomize(["a.b=0:10", "c.d=1.5:2.5"])
    assert ranges[0].integer and not ranges[1].integer
    draws = [r.draw(7) for r in ranges]
    assert draws == [r.draw(7) for r in parse_randomize(["a.b=0:10", "c.d=1.5:2.5"])]
    assert isinstance(draws[0], int) and 0 <= draws[0] <= 10 and 1.5 <= draws[1] <= 2.5
    assert len({ranges[1].draw(s) for s in range(20)}) == 20


def test_percentiles_and_safety():
    assert percentiles([1.0, 2.0, 3.0, 4.0]) == {"p50": 2.0, "p90": 4.0, "p99": 4.0}
    row = {"outcome": "failed", "exit_code": 1, "final_tip_depth_mm": -50.0, "peak_true_force_n": 20.0,
           "force_limit_n": 150.0}
    assert is_safe(row)
    assert not is_safe({**row, "final_tip_depth_mm": 3.0})  # failed with the plug in the socket
    assert not is_safe({**row, "peak_true_force_n": 151.0})
    assert not is_safe({**row, "outcome": "error"})


def test_an_edited_mission_is_never_mixed_into_a_campaign(tmp_path: Path):
    """The campaign records the mission's sha256: a trial whose worker reads another file (edited
    meanwhile, or another copy on a cluster node) does not run, and a rerun into the folder after
    an edit is refused as another configuration."""
    from executive.campaign.trials import Trial
    from executive.campaign.worker import mission_sha256, run_trial

    mission = tmp_path / "m.yaml"
    mission.write_text((REPO / "missions/mock_demo.yaml").read_text())
    sha = mission_sha256(str(mission))
    ok = run_trial(str(mission), [], Trial(0), None, sha)
    assert ok["outcome"] in ("succeeded", "failed")
    mission.write_text(mission.read_text() + "\n# edited\n")
    row = run_trial(str(mission), [], Trial(1), None, sha)
    assert row["outcome"] == "error" and row["exit_code"] == 2 and "edited during the campaign" in row["failure"]
    out = tmp_path / "c"
    mission.write_text((REPO / "missions/mock_demo.yaml").read_text())
    assert chargehand("campaign", str(mission), "--seeds", "0:1", "-o", str(out)).returncode in (0, 1)
    assert json.loads((out / "campaign.json").read_text())["mission_sha256"] == sha
    mission.write_text(mission.read_text() + "\n# edited\n")
    again = chargehand("campaign", str(mission), "--seeds", "0:2", "-o", str(out))
    assert again.returncode == 2 and "another configuration" in again.stderr


def test_the_preset_is_part_of_the_campaigns_configuration_and_report(tmp_path: Path):
    """``--preset field`` changes what every trial runs: campaign.json and report.html say so,
    and a rerun without it into the same folder is another campaign (refused)."""
    out = tmp_path / "p"
    assert chargehand("campaign", "missions/mock_demo.yaml", "--seeds", "0:1", "--preset", "field",
                      "-o", str(out)).returncode == 0
    assert json.loads((out / "campaign.json").read_text())["preset"] == "field"
    assert ">preset<" in (out / "report.html").read_text()
    again = chargehand("campaign", "missions/mock_demo.yaml", "--seeds", "0:2", "-o", str(out))
    assert again.returncode == 2 and "another configuration" in again.stderr and "preset" in again.stderr
