"""`chargehand ur-emulator` as a user runs it: it ends on SIGTERM and Ctrl-C with its camera
process (a spawned helper must not keep the signal handlers of the parent's script), and a
port already taken (while another runs) is one clear line and exit 4, not a traceback after a
minute."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest

from tests.ur.conftest import CHARGEHAND, REPO, start_emulator

pytestmark = [pytest.mark.sim, pytest.mark.realtime]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_the_emulator_and_its_camera_process_end_on_a_signal(sig: signal.Signals):
    emu = start_emulator("--frequency", "125", camera=True)
    try:
        if sig is signal.SIGINT:  # meanwhile: a second emulator on its ports
            cmd = [CHARGEHAND, "ur-emulator", "--host", emu.host, "--rtde-port", str(emu.ports["rtde"]),
                   "--no-camera"]
            t0 = time.monotonic()
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=REPO)
            assert proc.returncode == 4, proc.stderr
            assert "Traceback" not in proc.stderr and "already in use" in proc.stderr, proc.stderr
            assert time.monotonic() - t0 < 30
        emu.proc.send_signal(sig)
        assert emu.proc.wait(20) == 0
        assert "ur-emulator: stopped after" in emu.log()
    finally:
        emu.stop()
