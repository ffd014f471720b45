"""The peg-in-hole missions end to end on the simulated table, through the real command line,
read back from their recordings: success with the peg at the bottom and withdrawn, the learning
store growing by one cycle per success, Ctrl-C and a failure both ending with the peg withdrawn,
and the same seed giving the same run."""

from __future__ import annotations

import itertools
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from executive.inspect import summarize
from executive.observers.rerun_recorder import read_rows
from tests.executive.helpers import BIN, REPO, chargehand, rrd_verify

ROUND = "missions/peg_in_hole_round.yaml"
SQUARE = "missions/peg_in_hole_square.yaml"
pytestmark = [pytest.mark.sim, pytest.mark.slow]
RUN_TIMEOUT_S = 1200  # a run is ~15 s on an idle 2-core machine; shared machines are far slower


def learn_set(path: Path | None) -> list[str]:
    return ["--set", f"insert.peg_in.params.learning.file={path if path is not None else 'null'}"]


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("pih") / "learning.yaml"


@pytest.fixture(scope="module")
def round_run(tmp_path_factory: pytest.TempPathFactory, store: Path) -> tuple[subprocess.CompletedProcess[str], Path]:
    rrd = tmp_path_factory.mktemp("pih") / "round.rrd"
    return chargehand("run", ROUND, "--seed", "3", "--rrd", str(rrd), *learn_set(store), timeout=RUN_TIMEOUT_S), rrd


def test_the_round_peg_goes_to_the_bottom_and_comes_out(round_run):
    proc, rrd = round_run
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert rrd_verify(rrd).returncode == 0
    s = summarize(rrd)
    assert [p.state for p in s.phases] == ["clear_view", "locate", "insert/peg_in", "insert/watchdog", "withdraw",
                                           "succeeded"]
    f = s.figures
    assert f["max_insertion_depth_mm"] >= f["hole_depth_mm"] - 1.0 and f["final_depth_mm"] < -40
    assert f["faceplate_estimate_error_mm"] < 2.0 and f["faceplate_estimate_error_deg"] < 1.0
    insert = next(p for p in s.phases if p.state == "insert/peg_in")
    assert insert.outcome == "inserted" and insert.peak_force_n is not None and insert.peak_force_n < 50


def test_the_recording_shows_cloud_poses_trajectories_wrench_phase_and_cycle(round_run):
    _, rrd = round_run
    part = read_rows(rrd, "/world/pointcloud/part")
    assert part and len(part[-1]["Points3D:positions"]) > 500
    assert read_rows(rrd, "/world/estimated/faceplate") and read_rows(rrd, "/world/truth/faceplate")  # logged at tick 0, before the first motion
    for path in ("/world/trajectory/demonstrated", "/world/trajectory/planned", "/world/trajectory/executed"):
        assert read_rows(rrd, path), path
    reference = read_rows(rrd, "/plots/insert/force_reference_n")
    measured = read_rows(rrd, "/plots/insert/force_n")
    phase = read_rows(rrd, "/plots/insert/phase")
    assert len(reference) == len(measured) == len(phase) > 200
    x = [r["Scalars:scalars"][0] for r in phase]
    assert x[0] > 0.9 and x[-1] < 0.05 and all(b <= a + 1e-9 for a, b in itertools.pairwise(x))  # the phase only decays
    assert read_rows(rrd, "/plots/insert/learning_cycle")[0]["Scalars:scalars"] == 1.0  # one value: unwrapped
    error = read_rows(rrd, "/plots/perception/faceplate_error")[-1]["Scalars:scalars"]
    assert error[0] < 2.0 and error[1] < 1.0


def test_each_success_adds_a_learning_cycle(round_run, store, tmp_path):
    assert round_run[0].returncode == 0
    first = yaml.safe_load(store.read_text())
    assert first["cycles"] == 1 and len(first["history"]) == 1
    assert any(abs(v) > 1e-5 for row in first["offsets"] for v in row[:3])  # something was learned
    proc = chargehand("run", ROUND, "--seed", "3", "--no-rrd", "--quiet", *learn_set(store), timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    second = yaml.safe_load(store.read_text())
    assert second["cycles"] == 2 and [h["cycle"] for h in second["history"]] == [1, 2]
    assert second["history"][1]["execution_time_s"] <= second["history"][0]["execution_time_s"] + 0.05


def test_the_square_peg_mission_succeeds_and_a_seed_repeats_exactly(tmp_path):
    runs = []
    for name in ("a", "b"):
        rrd = tmp_path / f"{name}.rrd"
        proc = chargehand("run", SQUARE, "--seed", "5", "--rrd", str(rrd), "--quiet", *learn_set(None),
                          timeout=RUN_TIMEOUT_S)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        runs.append(rrd)
    s = summarize(runs[0])
    # seated: the true tip within 0.5 mm of the bottom (19.75 of 20 mm on this seed; 19.3-20.0 mm over
    # the 25 seeds of the campaign, docs/peg_in_hole.md), the peak force well under the 50 N limit
    assert s.figures["max_insertion_depth_mm"] >= s.figures["hole_depth_mm"] - 0.5 and s.figures["hole"] == "square_1"
    insert = next(p for p in s.phases if p.state == "insert/peg_in")
    assert insert.outcome == "inserted" and insert.peak_force_n is not None and insert.peak_force_n < 50
    a = [r["Scalars:scalars"] for r in read_rows(runs[0], "/plots/force_n")]
    b = [r["Scalars:scalars"] for r in read_rows(runs[1], "/plots/force_n")]
    assert a == b


def test_a_wrong_hole_estimate_fails_with_the_peg_withdrawn(tmp_path):
    rrd = tmp_path / "wrong.rrd"
    proc = chargehand("run", ROUND, "--seed", "3", "--rrd", str(rrd), "--quiet", *learn_set(None),
                      "--set", "locate.params.hole2part.translation_m=[-0.035, 0.0, 0.0]",
                      "--set", "insert.peg_in.params.max_time_factor=1.3", timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "failing state: insert" in proc.stdout
    s = summarize(rrd)
    assert [p.state for p in s.phases][-2:] == ["recover", "failed"]
    assert s.figures["final_depth_mm"] < -40 and s.figures["max_insertion_depth_mm"] < 5


def test_ctrl_c_during_the_insertion_withdraws_the_peg(tmp_path):
    rrd = tmp_path / "sigint.rrd"
    proc = subprocess.Popen([str(BIN / "chargehand"), "run", ROUND, "--seed", "3", "--rrd", str(rrd), *learn_set(None)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    deadline = time.time() + RUN_TIMEOUT_S
    line = ""
    while time.time() < deadline:
        line = proc.stdout.readline()
        if "-> insert/peg_in" in line or not line:
            break
    assert "-> insert/peg_in" in line
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=RUN_TIMEOUT_S)
    assert proc.returncode == 3, out + err
    assert rrd_verify(rrd).returncode == 0
    s = summarize(rrd)
    assert [p.state for p in s.phases][-2:] == ["abort", "preempted"]
    assert s.figures["final_depth_mm"] < -40
