"""The Rerun recording of a run: written, closed with its footer, readable, complete."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from executive.inspect import summarize
from executive.observers.rerun_recorder import RerunRecorder, read_rows
from tests.executive.helpers import BIN, REPO, chargehand, rrd_verify
from tests.executive.stubs import StubBackend


def test_mock_demo_recording_has_states_in_order_and_a_footer(tmp_path: Path):
    rrd = tmp_path / "demo.rrd"
    proc = chargehand("run", "missions/mock_demo.yaml", "--rrd", str(rrd))
    assert proc.returncode == 0, proc.stderr
    assert rrd_verify(rrd).returncode == 0
    rows = read_rows(rrd, "/executive/transitions")
    assert [r["target"] for r in rows if not r["target"].startswith("touch/")] == [
        "approach", "touch", "back_off", "hold", "succeeded"]
    assert all(isinstance(r["tick"], int) and r["sim_time"] is not None for r in rows)
    assert rows[1]["event"].endswith(".succeeded") and rows[1]["outcome"] == "succeeded"
    states = read_rows(rrd, "/executive/state")
    assert [s["StateChange:state"] for s in states][:3] == ["approach", "touch/motion", "back_off"]
    config = read_rows(rrd, "/executive/state", static=True)
    assert "touch/watchdog" in config[0]["StateConfiguration:values"]
    forces = read_rows(rrd, "/plots/force_n")
    assert len(forces) > 500 and len(forces[0]["Scalars:scalars"]) == 3
    summary = summarize(rrd)
    assert summary.outcome == "succeeded" and summary.exit_code == 0 and summary.mission == "mock_demo"
    touch = next(p for p in summary.phases if p.state == "touch/motion")
    assert touch.outcome == "contact" and touch.peak_force_n > 8


def test_failed_run_is_recorded_with_the_failing_state(tmp_path: Path):
    rrd = tmp_path / "fail.rrd"
    # a hold limit of 0.01 N trips at once on the noisy force: the mission ends failed
    proc = chargehand("run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--set", "hold.params.max_force_n=0.01")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "failing state: hold (force_limit" in proc.stdout
    assert rrd_verify(rrd).returncode == 0
    summary = summarize(rrd)
    assert summary.outcome == "failed" and summary.failed_state == "hold"


def test_exception_in_the_backend_still_closes_the_recording(tmp_path: Path, make_runner):
    class Exploding(StubBackend):
        def step(self, dt_s: float) -> None:
            if self.ticks == 3:
                raise RuntimeError("physics exploded")
            self.ticks += 1

    rrd = tmp_path / "crash.rrd"
    recorder = RerunRecorder(rrd)
    r = make_runner("""
        work: {skill: forever, on: {succeeded: succeeded}}
    """, backend=Exploding(), observers=[recorder])
    result = r.run()
    assert result.exit_code == 4
    assert rrd_verify(rrd).returncode == 0
    (row,) = read_rows(rrd, "/executive/result")
    assert row["outcome"] == "fault" and "physics exploded" in row["failure"]


def test_ctrl_c_preempts_through_recovery_and_closes_the_recording(tmp_path: Path):
    rrd = tmp_path / "sigint.rrd"
    mission = tmp_path / "long.yaml"
    mission.write_text((REPO / "missions/mock_demo.yaml").read_text().replace(
        "params: {duration_s: 0.5, max_force_n: 20}", "params: {duration_s: 600, max_force_n: 20}").replace(
        "on: {succeeded: succeeded, force_limit: failed}",
        "on: {succeeded: succeeded, force_limit: failed, preempted: retreat}\n"
        "    retreat:\n      skill: move_relative\n      params: {offset_m: [0, 0, -0.02]}\n"
        "      on: {succeeded: preempted, contact: failed}"))
    proc = subprocess.Popen([str(BIN / "chargehand"), "run", str(mission), "--rrd", str(rrd)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    line = ""
    assert proc.stdout is not None
    while time.time() < deadline:
        line = proc.stdout.readline()
        if "-> hold" in line:
            break
    assert "-> hold" in line
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, out + err
    assert "preempting" in err and "-> retreat" in out
    assert rrd_verify(rrd).returncode == 0
    summary = summarize(rrd)
    assert [p.state for p in summary.phases][-2:] == ["retreat", "preempted"]
    assert summary.exit_code == 3


def _long_mission(tmp_path: Path) -> Path:
    mission = tmp_path / "long.yaml"
    mission.write_text((REPO / "missions/mock_demo.yaml").read_text().replace(
        "params: {duration_s: 0.5, max_force_n: 20}", "params: {duration_s: 600, max_force_n: 20}"))
    return mission


def _run_until_hold(tmp_path: Path, rrd: Path) -> subprocess.Popen[str]:
    proc = subprocess.Popen([str(BIN / "chargehand"), "run", str(_long_mission(tmp_path)), "--rrd", str(rrd)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    assert proc.stdout is not None
    deadline = time.time() + 120
    while time.time() < deadline and "-> hold" not in proc.stdout.readline():
        pass
    time.sleep(1.0)
    return proc


def test_a_run_killed_outright_still_leaves_a_complete_recording(tmp_path: Path):
    """The recorder runs in its own process: SIGKILL to the run's process (nothing of it runs
    any more) ends the pipe, and the recorder closes the file with its footer; the run itself
    never ended, and the summary says so."""
    rrd = tmp_path / "killed.rrd"
    proc = _run_until_hold(tmp_path, rrd)
    proc.kill()
    proc.communicate(timeout=60)
    deadline = time.time() + 60
    while time.time() < deadline and (tmp_path / "killed.rrd.lock").exists():
        time.sleep(0.1)  # the recorder releases the lock once the file is closed
    assert rrd_verify(rrd).returncode == 0
    summary = summarize(rrd)
    assert not summary.complete and "did not finish" in summary.outcome
    assert [p.state for p in summary.phases][:1] == ["approach"]


def test_inspect_reads_a_recording_whose_writer_was_killed(tmp_path: Path):
    rrd = tmp_path / "killed.rrd"
    proc = _run_until_hold(tmp_path, rrd)
    os.killpg(proc.pid, signal.SIGKILL)  # the run and its recorder process: rows on disk, no footer
    proc.communicate(timeout=60)
    assert rrd_verify(rrd).returncode != 0          # no footer
    summary = summarize(rrd)                        # but still readable
    assert not summary.complete
    assert [p.state for p in summary.phases][:1] == ["approach"]


@pytest.mark.parametrize("content", [b"", b"not a recording at all"])
def test_inspect_refuses_what_is_not_a_recording(tmp_path: Path, content: bytes):
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(content)
    proc = chargehand("inspect", str(bad))
    assert proc.returncode == 2 and "chargehand:" in proc.stderr and "Traceback" not in proc.stderr
