"""A dead viewer (issue 8, class 4): ``--connect`` to an address where nothing listens never
blocks the robot's loop nor the exit. The run finishes on its own time, the user is told, the
flush is bounded (rerun's 5 s connect deadline), and the file recording beside it is whole."""

from __future__ import annotations

import socket
import subprocess
import time
from pathlib import Path

from tests.executive.helpers import BIN, REPO, rrd_verify


def _closed_port() -> int:
    with socket.socket() as s:  # bound then closed: nothing listens there
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_viewer_that_is_not_there_neither_stalls_the_run_nor_the_exit(tmp_path: Path):
    rrd = tmp_path / "dead-viewer.rrd"
    start = time.monotonic()
    proc = subprocess.run([str(BIN / "chargehand"), "run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--quiet",
                           "--connect", f"rerun+http://127.0.0.1:{_closed_port()}/proxy"],
                          cwd=REPO, capture_output=True, text=True, timeout=300)
    elapsed = time.monotonic() - start
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "outcome: succeeded" in out and "Traceback" not in out
    assert "RerunRecorder failed" in out or "connect" in out.lower()  # the user is told
    # the control loop did not wait for the viewer: the mission's 5.2 s ran in simulated time
    # as fast as ever ("N x real time" > 1)
    speed = float(out.split(" s wall (")[1].split("x real time")[0])
    assert speed > 1.0, out
    assert elapsed < 200, f"the exit took {elapsed:.0f} s"  # bounded; generous for a loaded machine
    assert rrd_verify(rrd).returncode == 0
