"""What a recording tells whoever reads it later: what made the run, and why it failed.

Each recording here comes from the real command line (``chargehand run``), read back with the
same reader ``chargehand inspect`` uses.
"""

from __future__ import annotations

import hashlib
import json
import re
from importlib.metadata import version
from pathlib import Path

import pytest

from executive.inspect import summarize
from executive.observers.rerun_recorder import OUTCOME_COLORS, RerunRecorder, default_blueprint, read_rows
from tests.executive.helpers import REPO, chargehand, rrd_verify
from tests.executive.stubs import StubBackend

FAIL_SETS = ("hold.params.max_force_n=0.01", "limits.max_force_n=55")  # the hold trips at once


@pytest.fixture(scope="module")
def ok_rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    rrd = tmp_path_factory.mktemp("ok") / "ok.rrd"
    proc = chargehand("run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--quiet", env={"RERUN_STRICT": "1"})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return rrd


@pytest.fixture(scope="module")
def failed_rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    rrd = tmp_path_factory.mktemp("fail") / "fail.rrd"
    sets = [a for s in FAIL_SETS for a in ("--set", s)]
    proc = chargehand("run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--seed", "7", "--rate-hz", "100",
                      "--quiet", *sets, env={"RERUN_STRICT": "1"})
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert rrd_verify(rrd).returncode == 0
    return rrd


# -- what made this run ------------------------------------------------------------------------
def test_the_recording_says_what_made_the_run(failed_rrd: Path):
    (run,) = read_rows(failed_rrd, "/executive/run", static=True)
    assert run["mission_sha256"] == hashlib.sha256((REPO / "missions/mock_demo.yaml").read_bytes()).hexdigest()
    assert run["version"] == version("chargehand")
    assert run["backend"] == "mock" and run["seed"] == 7 and run["rate_hz"] == 100
    for override in FAIL_SETS:
        assert override in run["overrides"]
    assert any("100" in o for o in run["overrides"] if "rate" in o)     # --rate-hz is an override too
    settings = json.loads(run["backend_settings"])
    assert settings["wall"]["stiffness_npm"] == 20000 and settings["force_noise_n"] == 0.1
    for override in FAIL_SETS:                                       # the one line the viewer shows
        assert override in run["TextLog:text"]


def test_inspect_prints_what_made_the_run(failed_rrd: Path):
    proc = chargehand("inspect", str(failed_rrd))
    assert proc.returncode == 0, proc.stderr
    block = proc.stdout.split("what made this run:")[1].split("\n\n")[0]
    sha = hashlib.sha256((REPO / "missions/mock_demo.yaml").read_bytes()).hexdigest()
    assert sha in block and version("chargehand") in block and "seed 7" in block and "100 Hz" in block
    settings = proc.stdout.split("backend settings (mock):")[1]
    assert '"stiffness_npm": 20000.0' in settings and max(len(line) for line in settings.splitlines()) <= 100
    for override in FAIL_SETS:
        assert override in block
    made = json.loads(chargehand("inspect", "--json", str(failed_rrd)).stdout)["provenance"]
    assert made["mission_sha256"] == sha and made["seed"] == 7 and made["backend"] == "mock"
    assert set(FAIL_SETS) <= set(made["overrides"]) and made["backend_settings"]["wall"]["stiffness_npm"] == 20000


def test_a_single_override_is_still_a_list(tmp_path: Path):
    rrd = tmp_path / "one.rrd"
    proc = chargehand("run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--quiet",
                      "--set", "hold.params.duration_s=0.1")
    assert proc.returncode == 0, proc.stderr
    assert summarize(rrd).provenance["overrides"] == ["hold.params.duration_s=0.1"]


# -- failure is obvious ------------------------------------------------------------------------
def test_a_failed_run_marks_where_and_why_it_failed(failed_rrd: Path):
    transitions = read_rows(failed_rrd, "/executive/transitions")
    failing = next(t for t in transitions if t.get("source") == "hold")
    # force_limit is one of hold's declared failures: WARN; every other transition INFO
    assert failing["outcome"] == "force_limit" and failing["TextLog:level"] == "WARN"
    assert {t["TextLog:level"] for t in transitions if t is not failing} == {"INFO"}
    (result,) = read_rows(failed_rrd, "/executive/result")
    assert result["TextLog:level"] == "ERROR"
    (failure,) = read_rows(failed_rrd, "/executive/failure")
    assert failure["TextLog:level"] == "ERROR" and failure["failed_state"] == "hold"
    assert failure["outcome"] == "force_limit" and "0.01 N" in failure["reason"]
    assert (failure["tick"], failure["sim_time"]) == (failing["tick"], failing["sim_time"])
    (marker,) = read_rows(failed_rrd, "/plots/executive/failure")
    assert marker["sim_time"] == failing["sim_time"] and marker["Scalars:scalars"] == 1.0


def test_a_successful_run_has_no_failure_marker_and_logs_at_info(ok_rrd: Path):
    assert read_rows(ok_rrd, "/executive/failure") == []
    assert read_rows(ok_rrd, "/plots/executive/failure") == []
    assert read_rows(ok_rrd, "/plots/executive/failure", static=True) == []  # no empty series in the legend
    assert {t["TextLog:level"] for t in read_rows(ok_rrd, "/executive/transitions")} == {"INFO"}
    assert read_rows(ok_rrd, "/executive/result")[0]["TextLog:level"] == "INFO"


def test_outcome_lanes_have_their_colours(ok_rrd: Path):
    (config,) = read_rows(ok_rrd, "/executive/state", static=True)
    colors = dict(zip(config["StateConfiguration:values"], config["StateConfiguration:colors"], strict=True))
    assert colors["succeeded"] == OUTCOME_COLORS["succeeded"] and colors["failed"] == OUTCOME_COLORS["failed"]
    assert colors["fault"] == OUTCOME_COLORS["fault"]         # a hard fault ends on a lane value too
    assert colors["hold"] not in OUTCOME_COLORS.values()


def test_the_viewer_opens_on_the_run_clock():
    assert default_blueprint().time_panel.timeline == "sim_time"


def test_a_timeout_warns_and_a_fault_is_an_error(tmp_path: Path, make_runner):
    class Exploding(StubBackend):
        def step(self, dt_s: float) -> None:
            if self.ticks == 30:
                raise RuntimeError("physics exploded")
            self.ticks += 1

    rrd = tmp_path / "fault.rrd"
    r = make_runner("""
        stuck: {skill: forever, timeout_s: 0.05, on: {succeeded: succeeded, failed: work}}
        work: {skill: forever, on: {succeeded: succeeded}}
    """, backend=Exploding(), observers=[RerunRecorder(rrd)])
    assert r.run().exit_code == 4
    timeout = next(t for t in read_rows(rrd, "/executive/transitions") if t.get("source") == "stuck")
    assert timeout["outcome"] == "timeout" and timeout["TextLog:level"] == "WARN"
    (result,) = read_rows(rrd, "/executive/result")
    assert result["TextLog:level"] == "ERROR"
    (failure,) = read_rows(rrd, "/executive/failure")
    assert failure["outcome"] == "fault" and "physics exploded" in failure["reason"]
    assert failure["tick"] == result["tick"] and failure["failed_state"] == "work"  # where and in what it ended


# -- inspect -----------------------------------------------------------------------------------
def _floats(value: object) -> list[float]:
    if isinstance(value, float):
        return [value]
    if isinstance(value, dict):
        return [f for v in value.values() for f in _floats(v)]
    if isinstance(value, list):
        return [f for v in value for f in _floats(v)]
    return []


def test_inspect_rounds_times_and_does_not_repeat_a_siblings_figures(ok_rrd: Path):
    out = chargehand("inspect", "--json", str(ok_rrd)).stdout
    data = json.loads(out)
    noisy = [f for f in _floats(data) if len(repr(f).split(".")[-1]) > 6 and "e" not in repr(f)]
    assert noisy == [], noisy
    text = chargehand("inspect", str(ok_rrd)).stdout
    assert not re.search(r"\d\.\d{7,}", text)
    phases = {p["state"]: p for p in data["phases"]}
    watchdog, motion = phases["touch/watchdog"], phases["touch/motion"]
    assert watchdog["same_as"] == "touch/motion" and watchdog["peak_force_n"] is None
    assert motion["peak_force_n"] > 8
    (row,) = [line for line in text.splitlines() if line.startswith("touch/watchdog")]
    assert "(as touch/motion)" in row and f"{motion['peak_force_n']:.1f}" not in row


def test_inspect_compare_puts_two_runs_side_by_side(ok_rrd: Path, failed_rrd: Path):
    proc = chargehand("inspect", "--compare", str(ok_rrd), str(failed_rrd))
    assert proc.returncode == 0, proc.stderr
    rows = {line.split()[0]: line.split() for line in proc.stdout.splitlines() if line.split()}
    # hold: 0.504 s (125 Hz, full hold) against one tick (100 Hz, tripped at once)
    assert rows["hold"][1:3] == ["0.504", "0.010"] and rows["hold"][3] == "0.02"
    assert rows["hold"][4:6] == ["succeeded", "force_limit"]
    assert rows["touch/watchdog"][1:3] == ["=", "="]
    assert "seed: A 0, B 7" in proc.stdout and "failing state hold" in proc.stdout
    data = json.loads(chargehand("inspect", "--compare", str(ok_rrd), str(failed_rrd), "--json").stdout)
    hold = next(p for p in data["phases"] if p["state"] == "hold")
    assert hold["a"]["outcome"] == "succeeded" and hold["b"]["outcome"] == "force_limit" and hold["ratio"] == 0.02
    assert data["differences"]["seed"] == {"a": 0, "b": 7}


@pytest.mark.parametrize("bad", ["missing.rrd", "corrupt.rrd"])
def test_inspect_compare_refuses_a_missing_or_corrupt_file(tmp_path: Path, ok_rrd: Path, bad: str):
    (tmp_path / "corrupt.rrd").write_bytes(b"RRF2 but not really a recording")
    proc = chargehand("inspect", "--compare", str(ok_rrd), str(tmp_path / bad))
    assert proc.returncode == 2
    assert f"chargehand: {tmp_path / bad}:" in proc.stderr and "Traceback" not in proc.stderr
