"""The EV charging mission end to end on the simulated cell, read back from its recording.

One seed for the success path, plus the failure paths a user must be able to trust: a cover
that will not open, a plug that jams, Ctrl-C during the insertion. Every failure must end with
the plug withdrawn and the failing state named.
"""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest

from executive.inspect import summarize
from executive.observers.rerun_recorder import read_rows
from tests.executive.helpers import BIN, REPO, chargehand, rrd_verify

MISSION = "missions/ev_charging.yaml"
pytestmark = pytest.mark.sim


def _phase(summary, state: str):
    return next(p for p in summary.phases if p.state == state)


@pytest.fixture(scope="module")
def success_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[subprocess.CompletedProcess[str], Path]:
    rrd = tmp_path_factory.mktemp("ev") / "ev.rrd"
    return chargehand("run", MISSION, "--seed", "3", "--rrd", str(rrd)), rrd


def test_mission_succeeds_with_the_plug_seated(success_run):
    proc, rrd = success_run
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert rrd_verify(rrd).returncode == 0
    s = summarize(rrd)
    assert s.outcome == "succeeded" and s.exit_code == 0
    # the cover opened, the plug reached the seat (within 1 mm of 25 mm), then came out
    assert s.figures["cover_angle_deg"] > 80
    assert s.figures["max_insertion_depth_mm"] >= s.figures["socket_depth_mm"] - 1.0
    assert s.figures["final_tip_depth_mm"] < -40
    push = _phase(s, "insert/plug_in/push")
    assert push.outcome == "inserted"
    assert push.peak_force_n is not None and push.peak_force_n <= 100
    assert push.peak_lateral_force_n is not None and push.peak_lateral_force_n <= 20


def test_recording_shows_the_states_in_order(success_run):
    _, rrd = success_run
    order = [p.state for p in summarize(rrd).phases]
    expected = ["open_cover/survey", "open_cover/locate", "open_cover/look", "open_cover/relocate",
                "open_cover/approach", "open_cover/touch", "open_cover/slide", "insert/plug_in/align",
                "insert/watchdog", "insert/plug_in/push", "charge", "unplug", "succeeded"]
    assert order == expected


def test_recording_carries_perception_forces_and_the_gate(success_run):
    _, rrd = success_run
    images = read_rows(rrd, "/camera/image")
    assert len(images) >= 5                             # every frame perception used
    corners = read_rows(rrd, "/camera/image/corners")
    assert corners and len(corners[-1]["Points2D:positions"]) == 4
    errors = read_rows(rrd, "/plots/perception/port_error")
    position_mm, rotation_deg = errors[-1]["Scalars:scalars"]
    assert position_mm < 1.0 and rotation_deg < 0.5   # the fine estimate, against ground truth
    gate = read_rows(rrd, "/plots/insert/gate")
    features = read_rows(rrd, "/plots/insert/features")
    assert len(gate) == len(features) > 5
    assert len(read_rows(rrd, "/plots/force_n")) > 2000 and len(read_rows(rrd, "/plots/torque_nm")) > 2000
    joints = read_rows(rrd, "/world/robot/joints/shoulder_pan_joint")
    assert len(joints) > 100
    transitions = read_rows(rrd, "/executive/transitions")
    assert all(r["tick"] is not None and r["sim_time"] is not None for r in transitions)


def test_same_seed_same_run(success_run, tmp_path: Path):
    _, rrd = success_run
    again = tmp_path / "again.rrd"
    assert chargehand("run", MISSION, "--seed", "3", "--rrd", str(again), "--quiet").returncode == 0
    first, second = summarize(rrd), summarize(again)
    assert [(p.state, p.start_s, p.end_s, p.outcome) for p in first.phases] == \
           [(p.state, p.start_s, p.end_s, p.outcome) for p in second.phases]
    a = [r["Scalars:scalars"] for r in read_rows(rrd, "/plots/force_n")]
    b = [r["Scalars:scalars"] for r in read_rows(again, "/plots/force_n")]
    assert a == b


def test_a_stuck_cover_is_retried_once_then_the_mission_fails_retracted(tmp_path: Path):
    rrd = tmp_path / "stuck.rrd"
    proc = chargehand("run", MISSION, "--seed", "3", "--rrd", str(rrd), "--quiet",
                      "--set", "robot.settings.sim.cover.detent_torque_nm=1.0")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "failing state: open_cover/slide (cover_stuck" in proc.stdout
    s = summarize(rrd)
    states = [p.state for p in s.phases]
    assert states.count("open_cover/slide") == 2          # re-located and re-approached once
    assert states[-2:] == ["recover", "failed"] and s.figures["cover_angle_deg"] < 10


def test_a_jammed_plug_is_withdrawn(tmp_path: Path):
    rrd = tmp_path / "jam.rrd"
    proc = chargehand("run", MISSION, "--seed", "3", "--rrd", str(rrd), "--quiet",
                      "--set", "insert.plug_in.align.params.offset_m=[0.0045, 0.0]",
                      "--set", "insert.plug_in.push.params.max_corrections=3",
                      "--set", "insert.plug_in.push.params.search_radius_m=0.0")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "failing state: insert/plug_in/push (jammed" in proc.stdout
    s = summarize(rrd)
    assert [p.state for p in s.phases][-2:] == ["recover", "failed"]
    assert s.figures["final_tip_depth_mm"] < -40            # withdrawn


def test_flat_on_the_face_the_spiral_search_finds_the_socket(tmp_path: Path):
    """3 mm off (twice the chamfer: the plug lands flat on the face, where the paper's
    lateral-force corrections have nothing to go by): the spiral search finds the opening."""
    rrd = tmp_path / "spiral.rrd"
    proc = chargehand("run", MISSION, "--seed", "3", "--rrd", str(rrd),
                      "--set", "insert.plug_in.align.params.offset_m=[0.0, -0.003]")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "spiral search out to 4.0 mm" in proc.stdout
    s = summarize(rrd)
    assert s.figures["max_insertion_depth_mm"] >= s.figures["socket_depth_mm"] - 1.0
    assert _phase(s, "insert/plug_in/push").peak_force_n <= 60


def test_ctrl_c_while_charging_withdraws_the_plug(tmp_path: Path):
    rrd = tmp_path / "sigint.rrd"
    proc = subprocess.Popen([str(BIN / "chargehand"), "run", MISSION, "--seed", "3", "--rrd", str(rrd),
                             "--set", "charge.params.duration_s=600"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    deadline = time.time() + 300
    line = ""
    while time.time() < deadline:
        line = proc.stdout.readline()
        if "-> charge" in line or not line:
            break
    assert "-> charge" in line
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 3, out + err
    assert rrd_verify(rrd).returncode == 0
    s = summarize(rrd)
    assert [p.state for p in s.phases][-2:] == ["abort", "preempted"]
    assert s.figures["final_tip_depth_mm"] < -40
