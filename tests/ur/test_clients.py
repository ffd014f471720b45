"""Real clients accept the emulator: ur-rtde's RTDEReceiveInterface at 500 Hz and its
DashboardClient (independent implementations), our RTDE client's NOT_FOUND and IN_USE
handling, and the 30003 realtime packet layout."""

from __future__ import annotations

import socket
import struct
import time

import pytest

from hardware.errors import ConfigError
from hardware.ur import rtde_types as rt
from hardware.ur.rtde_client import RtdeClient
from tests.ur.conftest import EmulatorProcess, start_emulator

pytestmark = [pytest.mark.sim, pytest.mark.realtime]


@pytest.fixture(scope="module")
def emu500():
    emu = start_emulator(rtde_30004=True)
    yield emu
    emu.stop()


def test_ur_rtde_receive_interface_reads_state_at_500_hz(emu500: EmulatorProcess):
    rtde_receive = pytest.importorskip("rtde_receive")
    r = rtde_receive.RTDEReceiveInterface(emu500.host, 500.0)
    try:
        assert r.isConnected()
        t0, w0 = r.getTimestamp(), time.monotonic()
        time.sleep(1.0)
        elapsed = r.getTimestamp() - t0
        assert elapsed == pytest.approx(time.monotonic() - w0, abs=0.15)  # the controller keeps wall-clock pace
        q, pose, force = r.getActualQ(), r.getActualTCPPose(), r.getActualTCPForce()
        assert len(q) == 6 and q[0] == pytest.approx(3.404, abs=1e-3)
        assert pose[:3] == pytest.approx([0.45, 0.15, 0.50], abs=2e-3)  # the cell's home TCP
        assert len(force) == 6 and all(abs(f) < 30 for f in force)
        assert r.getRobotMode() == 7 and r.getSafetyMode() == 1 and not r.isProtectiveStopped()
        emu500.fault("protective_stop")
        deadline = time.monotonic() + 2
        while not r.isProtectiveStopped() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert r.isProtectiveStopped() and r.getSafetyMode() == rt.SAFETY_PROTECTIVE_STOP
    finally:
        r.disconnect()


def test_ur_rtde_dashboard_client(emu500: EmulatorProcess):
    dashboard_client = pytest.importorskip("dashboard_client")
    d = dashboard_client.DashboardClient(emu500.host, emu500.ports["dashboard"])
    d.connect()
    try:
        assert d.isConnected()
        assert d.isInRemoteControl()
        assert "5.11" in d.polyscopeVersion()
        assert d.robotmode() == "Robotmode: RUNNING"
        assert d.safetystatus().startswith("Safetystatus:")
        d.powerOn()
        d.brakeRelease()
        d.closeSafetyPopup()
    finally:
        d.disconnect()


def test_unknown_outputs_are_named_and_inputs_in_use_are_refused(emu500: EmulatorProcess):
    client = RtdeClient(emu500.host, emu500.ports["rtde"])
    client.connect()
    with pytest.raises(ConfigError, match="actual_tcp_pose_typo"):
        client.setup_outputs(["timestamp", "actual_tcp_pose_typo"], 125)
    client.close()
    a, b = RtdeClient(emu500.host, emu500.ports["rtde"]), RtdeClient(emu500.host, emu500.ports["rtde"])
    a.connect(), b.connect()
    try:
        reply_a = a._request(rt.CONTROL_PACKAGE_SETUP_INPUTS, b"input_int_register_30")
        reply_b = b._request(rt.CONTROL_PACKAGE_SETUP_INPUTS, b"input_int_register_30")
        assert reply_a[0] > 0 and reply_a[1:] == b"INT32"
        assert reply_b[0] == 0 and reply_b[1:] == b"IN_USE"
    finally:
        a.close(), b.close()


def test_realtime_port_streams_the_1116_byte_packet(emu500: EmulatorProcess):
    with socket.create_connection((emu500.host, emu500.ports["realtime"]), timeout=2) as s:
        buf = b""
        while len(buf) < 2 * 1116:
            buf += s.recv(65536)
    (length,) = struct.unpack(">i", buf[:4])
    assert length == 1116
    doubles = struct.unpack(">139d", buf[4:1116])
    assert doubles[31] == pytest.approx(3.404, abs=1e-3)  # q_actual[0]
    assert doubles[94] == 7  # robot_mode RUNNING
