"""``chargehand campaign --engine ray``: the same trials as the local engine, streamed into the
same results folder; Ctrl-C ends it with exit 3; without Ray, exit 2 before anything runs."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import time
from pathlib import Path

import pytest

from executive.campaign.trials import Trial
from executive.campaign.worker import run_trial
from tests.executive.helpers import BIN, REPO, chargehand

FAULT = "skill_raises:state=hold,after_s=0.2"
KEPT = ("seed", "fault", "outcome", "exit_code", "failed_state", "failure", "sim_time_s", "peak_force_n")


def _same(row: dict) -> dict:
    return {k: row.get(k) for k in KEPT}


def test_without_ray_the_engine_is_refused_before_anything_runs(tmp_path: Path):
    fake = tmp_path / "noray" / "ray"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('No module named ray')\n")
    proc = chargehand("campaign", "missions/mock_demo.yaml", "--seeds", "0:2", "--engine", "ray",
                      env={"PYTHONPATH": str(fake.parent)})
    assert proc.returncode == 2, proc.stderr
    assert "pip install 'chargehand[ray]'" in proc.stderr and "seed" not in proc.stdout
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_address_needs_the_ray_engine():
    proc = chargehand("campaign", "missions/mock_demo.yaml", "--address", "auto")
    assert proc.returncode == 2 and "--address: only with --engine ray" in proc.stderr


def test_ray_tasks_compute_each_trial_as_the_local_worker_does():
    ray = pytest.importorskip("ray")
    from executive.campaign.ray_engine import run_trials

    mission = str(REPO / "missions/mock_demo.yaml")
    trials = [Trial(0), Trial(1), Trial(2, FAULT)]
    local = {t.key: run_trial(mission, [], t, None) for t in trials}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, object_store_memory=100 * 1024 * 1024)
    try:
        booked: list[tuple[int, str]] = []
        rows = run_trials(mission, [], trials, [None] * 3, lambda t, row, rrd: booked.append(t.key), lambda: 0)
    finally:
        ray.shutdown()
    assert sorted(booked) == sorted(t.key for t in trials)
    by_key = {(r["seed"], r["fault"]): r for r in rows}
    assert {k: _same(r) for k, r in by_key.items()} == {k: _same(r) for k, r in local.items()}
    assert [by_key[t.key]["exit_code"] for t in trials] == [0, 0, 1]  # the faulted seed fails, the others succeed
    assert "InjectedFault" in by_key[(2, FAULT)]["failure"]


def _rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "trials.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_ray_campaign_resumes_its_folder_and_ctrl_c_ends_it_with_exit_3(tmp_path: Path):
    pytest.importorskip("ray")
    out_dir = tmp_path / "c"
    args = [str(BIN / "chargehand"), "campaign", "missions/mock_demo.yaml", "--jobs", "2", "--engine", "ray",
            "--faults", FAULT, "-o", str(out_dir)]
    first = subprocess.run([*args, "--seeds", "0:2"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert first.returncode == 1 and "2 of 2 ended safe" in first.stdout, first.stderr
    proc = subprocess.Popen([*args, "--seeds", "0:200", "--json"], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:  # wait for the first trial of this run
        if len(_rows(out_dir)) >= 3:
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the campaign ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert "Traceback" not in err and "preempting the running trials" in err
    report = json.loads(out)
    rows = _rows(out_dir)
    seeds = [int(r["seed"]) for r in rows]
    assert len(seeds) == len(set(seeds)) and {0, 1} <= set(seeds)  # 0 and 1 were not run again
    assert report["interrupted"] and report["asked"] == 200 and report["runs"] == len(rows)
    assert len(report["unfinished_seeds"]) + len(rows) == 200
    assert all(r["outcome"] == "failed" and r["safe"] == "True" and "InjectedFault" in r["failure"] for r in rows)
    assert len(list((out_dir / "rrd").glob("*.rrd"))) >= len(rows)  # every failed trial's recording
    assert json.loads((out_dir / "summary.json").read_text())["interrupted"]
    assert subprocess.run(["pgrep", "-f", "ray::_trial_task"], capture_output=True).returncode == 1
