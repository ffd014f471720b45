"""Signals at every moment (issue 8, class 5): Ctrl-C or SIGTERM at any time, from the
interpreter's start to its exit, ends ``chargehand run`` with exit code 3, no traceback, and a
recording that verifies (when the run got far enough to open one); an interrupted campaign
exits 3 and names the seeds that did not finish."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.executive.helpers import BIN, REPO, rrd_verify


def _run_and_signal(tmp: Path, delay_s: float, sig: int) -> tuple[int, str, Path]:
    rrd = tmp / f"run-{delay_s:.3f}.rrd"
    proc = subprocess.Popen([str(BIN / "chargehand"), "run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--quiet"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(delay_s)
    if proc.poll() is None:
        proc.send_signal(sig)
    out, _ = proc.communicate(timeout=120)
    return proc.returncode, out, rrd


def test_a_signal_at_a_random_moment_ends_with_exit_3_and_a_whole_recording(tmp_path: Path):
    # the run takes ~2-4 s from start-up to exit on this machine: moments are spread over it
    rng = random.Random(8)
    moments = sorted(rng.uniform(0.05, 4.0) for _ in range(8))
    for i, delay in enumerate(moments):
        sig = signal.SIGINT if i % 2 == 0 else signal.SIGTERM
        rc, out, rrd = _run_and_signal(tmp_path, delay, sig)
        assert "Traceback" not in out, out
        if rc == 0:  # the process had already exited: nothing to interrupt
            assert "outcome: succeeded" in out
            continue
        assert rc == 3, f"{signal.Signals(sig).name} after {delay:.2f} s: exit {rc}\n{out}"
        if rrd.exists():
            verified = rrd_verify(rrd)
            assert verified.returncode == 0, f"after {delay:.2f} s: {verified.stdout}{verified.stderr}"


def _group(pgid: int) -> list[str]:
    """Live (not zombie) processes of a process group."""
    ps = subprocess.run(["ps", "-o", "pid=,stat=,args=", "-g", str(pgid)], capture_output=True, text=True)
    return [line for line in ps.stdout.splitlines() if line.split()[1][0] != "Z"]


def test_a_terminal_ctrl_c_while_the_recorder_process_starts(tmp_path: Path):
    """A terminal's Ctrl-C signals the whole process group: also the recorder's process, which
    the console script starts first and which spends its first second starting an interpreter
    and importing Rerun. Whatever the moment, the command exits 3 with no traceback (from
    either process) and leaves no process behind."""
    import os

    # from the moment the command has a child process (its own handlers are installed by then:
    # the interpreter's first ~30 ms, before any of its code runs, are not ours to protect),
    # dense over the child's interpreter start, then sparse
    for delay in (0.0, 0.02, 0.04, 0.06, 0.09, 0.12, 0.16, 0.2, 0.3, 0.6):
        rrd = tmp_path / f"group-{delay:.3f}.rrd"
        proc = subprocess.Popen([str(BIN / "chargehand"), "run", "missions/mock_demo.yaml", "--rrd", str(rrd),
                                 "--quiet"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        deadline = time.monotonic() + 30
        while len(_group(proc.pid)) < 2 and time.monotonic() < deadline:
            time.sleep(0.002)
        time.sleep(delay)
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=120)
        assert "Traceback" not in out and "KeyboardInterrupt" not in out, f"after {delay:.2f} s:\n{out}"
        assert proc.returncode in (0, 3), f"after {delay:.2f} s: exit {proc.returncode}\n{out}"
        deadline = time.monotonic() + 10
        while _group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group(proc.pid), f"after {delay:.2f} s, still there: {_group(proc.pid)}"
        if rrd.exists():
            assert rrd_verify(rrd).returncode == 0, f"after {delay:.2f} s"


def test_a_terminal_ctrl_c_while_the_render_process_starts(tmp_path: Path):
    """The same for the simulated cell's render process, started by a paced run once its
    backend is up (it spends ~0.5 s importing numpy and PyBullet): exit 3 through the recovery
    path or before anything moved, no traceback from either process, nothing left."""
    import os

    for delay in (0.0, 0.03, 0.08, 0.15):
        proc = subprocess.Popen([str(BIN / "chargehand"), "run", "missions/ev_charging.yaml", "--realtime",
                                 "--no-rrd", "--quiet"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        deadline = time.monotonic() + 60
        while len(_group(proc.pid)) < 2 and time.monotonic() < deadline:  # the render process is there
            time.sleep(0.002)
        time.sleep(delay)
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=120)
        assert "Traceback" not in out and "KeyboardInterrupt" not in out, f"after {delay:.2f} s:\n{out}"
        assert proc.returncode == 3, f"after {delay:.2f} s: exit {proc.returncode}\n{out}"
        deadline = time.monotonic() + 10
        while _group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group(proc.pid), f"after {delay:.2f} s, still there: {_group(proc.pid)}"


def test_two_signals_stop_hard_and_still_close_the_recording(tmp_path: Path):
    rrd = tmp_path / "hard.rrd"
    # on the wall clock, so that the recovery path is still moving when the second signal comes
    proc = subprocess.Popen([str(BIN / "chargehand"), "run", "missions/mock_demo.yaml", "--rrd", str(rrd),
                             "--realtime"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    for line in proc.stdout:  # wait until the run is under way
        if "-> touch" in line:  # touch is preempted into back_off, its recovery path
            break
    proc.send_signal(signal.SIGINT)
    time.sleep(0.3)  # two pending SIGINTs would be delivered as one
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 3 and "hard stop" in out and "Traceback" not in out
    assert rrd_verify(rrd).returncode == 0


@pytest.mark.slow
def test_an_interrupted_campaign_exits_3_and_reports_the_unfinished_seeds(tmp_path: Path):
    proc = subprocess.Popen([str(BIN / "chargehand"), "campaign", "missions/mock_demo.yaml", "--seeds", "0:100",
                             "--jobs", "1", "--json"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(6.0)  # start-up, then a few seeds of 0.7-2 s each: 100 seeds take minutes
    assert proc.poll() is None, "the campaign ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    report = json.loads(out)
    assert report["interrupted"] and report["asked"] == 100
    assert report["unfinished_seeds"] and len(report["unfinished_seeds"]) + report["runs"] == 100
    assert "Traceback" not in err
