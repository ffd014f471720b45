"""Recordings survive the disk and each other (issue 8, class 6): a second run aimed at a
recording another run is writing is told and moves nothing; a lock left by a killed run is
taken over; a write that fails (here a file-size limit, as a full disk would) mid-run or at the start makes the run a
failure that says so, after the robot was made safe, instead of printing an unreadable path."""

from __future__ import annotations

import resource
import signal
import subprocess
import time
from pathlib import Path

from tests.executive.helpers import BIN, REPO, rrd_verify

CHARGEHAND = str(BIN / "chargehand")


def test_a_second_run_on_the_same_recording_is_refused_and_the_first_file_stays_whole(tmp_path: Path):
    rrd = tmp_path / "shared.rrd"
    # the first run holds for a minute on the wall clock: it is still writing when the second
    # one has started, however slow the machine; then it is interrupted (recovery path, exit 3)
    first = subprocess.Popen([CHARGEHAND, "run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--realtime",
                              "--set", "root.states.hold.params.duration_s=60"],
                             cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert first.stdout is not None
    for line in first.stdout:  # the first run is under way: its recording is open
        if "-> approach" in line:
            break
    second = subprocess.run([CHARGEHAND, "run", "missions/mock_demo.yaml", "--rrd", str(rrd)], cwd=REPO,
                            capture_output=True, text=True, timeout=300)
    first.send_signal(signal.SIGINT)
    out, _ = first.communicate(timeout=300)
    assert second.returncode == 2, second.stdout + second.stderr
    assert f"another run (pid {first.pid}) is writing this recording" in second.stderr
    assert "-> approach" not in second.stdout  # nothing moved
    assert first.returncode == 3, out
    assert rrd_verify(rrd).returncode == 0
    assert not (tmp_path / "shared.rrd.lock").exists()


def test_a_lock_left_by_a_killed_run_is_taken_over(tmp_path: Path):
    gone = subprocess.Popen(["true"])
    gone.wait()
    rrd = tmp_path / "stale.rrd"
    (tmp_path / "stale.rrd.lock").write_text(f"{gone.pid}\n")
    proc = subprocess.run([CHARGEHAND, "run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--quiet"], cwd=REPO,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert rrd_verify(rrd).returncode == 0


def _small_files() -> None:  # in the child: writes past 1 MiB fail with EFBIG, as on a disk that fills
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # (the mock run's recording is ~4 MB)
    resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 20, 1 << 20))


def _tiny_files() -> None:  # not even the recording's first bytes fit
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4 * 1024, 4 * 1024))


def test_a_recording_that_could_not_be_written_fails_the_run_after_the_robot_is_safe(tmp_path: Path):
    rrd = tmp_path / "full.rrd"
    start = time.monotonic()
    proc = subprocess.run([CHARGEHAND, "run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--quiet"], cwd=REPO,
                          capture_output=True, text=True, timeout=300, preexec_fn=_small_files)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out
    assert "outcome: succeeded" in out  # the mission itself ran to its end, the robot stopped
    assert "the recording is not complete" in out and "Traceback" not in out
    assert f"recording: {rrd}" not in proc.stdout  # no path printed as if it were readable
    assert time.monotonic() - start < 300


def test_a_recording_that_cannot_even_start_is_refused_before_anything_moves(tmp_path: Path):
    rrd = tmp_path / "none.rrd"
    proc = subprocess.run([CHARGEHAND, "run", "missions/mock_demo.yaml", "--rrd", str(rrd)], cwd=REPO,
                          capture_output=True, text=True, timeout=300, preexec_fn=_tiny_files)
    out = proc.stdout + proc.stderr
    assert "Traceback" not in out
    if proc.returncode == 2:  # Rerun's set_sinks blocked on the dead file: stopped before the backend existed
        assert "could not be started" in proc.stderr and "nothing moved" in proc.stderr
        assert "-> approach" not in proc.stdout
    else:  # or the SDK dropped the write and the run went on: then the end says so
        assert proc.returncode == 1 and "the recording is not complete" in out, out
    assert not (tmp_path / "none.rrd.lock").exists()


def _ours(marker: str) -> list[int]:
    """Processes (besides this one) whose environment carries ``marker``."""
    found = []
    for env in Path("/proc").glob("[0-9]*/environ"):
        try:
            if marker.encode() in env.read_bytes():
                found.append(int(env.parent.name))
        except OSError:
            continue
    return found


def test_a_run_that_ends_before_recording_leaves_no_recorder_process(tmp_path: Path):
    """The console script starts the recorder's process before it parses the arguments; every
    way of ending before the recording opens ends that process too, at once, and creates no file."""
    import os
    import uuid

    marker = f"CHARGEHAND_TEST_MARK={uuid.uuid4().hex}"
    env = {**os.environ, marker.split("=")[0]: marker.split("=")[1]}
    rrd = tmp_path / "never.rrd"
    cases = [(["missions/mock_demo.yaml", "--rrd", str(rrd), "--bogus"], 2, "unrecognized arguments"),
             (["missions/missing.yaml", "--rrd", str(rrd)], 2, "cannot read file"),
             (["missions/mock_demo.yaml", "--rrd", str(rrd), "--rate-hz", "0"], 2, "--rate-hz"),
             (["missions/mock_demo.yaml", "--rrd", str(rrd), "--set", "robot.bogus=1"], 2, "robot.bogus")]
    for args, code, says in cases:
        start = time.monotonic()
        proc = subprocess.run([CHARGEHAND, "run", *args], cwd=REPO, env=env, capture_output=True, text=True,
                              timeout=120)
        took = time.monotonic() - start
        assert proc.returncode == code, (args, proc.stdout + proc.stderr)
        assert says in proc.stderr, (args, proc.stderr)
        assert "Traceback" not in proc.stderr
        assert _ours(marker) == [], f"{args}: a process of the command is still there"
        assert took < 60, f"{args}: took {took:.1f} s"  # not a timing test: a join that hung would take the 5 s x2
    assert not rrd.exists() and not (tmp_path / "never.rrd.lock").exists()


def test_a_recorder_process_killed_before_the_run_opens_it_is_refused_before_anything_moves(tmp_path: Path):
    """The recorder's process dies (killed) while the command is still loading: the run says it
    cannot open the recording and exits 2 before anything moves (it once exited 0 silently:
    the pipe's BrokenPipeError was taken for a closed stdout)."""
    import os

    rrd = tmp_path / "orphan.rrd"
    proc = subprocess.Popen([CHARGEHAND, "run", "missions/mock_demo.yaml", "--rrd", str(rrd)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 30
    kids: list[str] = []
    while not kids and time.monotonic() < deadline:
        kids = subprocess.run(["pgrep", "-P", str(proc.pid), "-f", "multiprocessing-fork"], capture_output=True,
                              text=True).stdout.split()
        time.sleep(0.005)
    assert kids, "the console script started no recorder process"
    for pid in kids:
        os.kill(int(pid), signal.SIGKILL)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 2, out
    assert "cannot open the recording" in out and "recorder process ended at start" in out, out
    assert "-> approach" not in out and "Traceback" not in out  # nothing moved
