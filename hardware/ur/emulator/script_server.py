"""Ports 30001 (primary), 30002 (secondary) and 30003 (realtime): URScript intake on all
three, the 10 Hz robot-state stream with robot messages on 30001/30002, and the realtime
packet (1116 bytes, e-Series layout) on 30003 every controller cycle.

Script framing as on a controller: a program is ``def name():`` (or ``sec``) in column 0 up
to ``end`` in column 0; any other line runs as a one-line program.
"""

from __future__ import annotations

import struct

import numpy as np

from hardware.ur.emulator.controller import EmulatedController, Message, Snapshot
from hardware.ur.emulator.net import Client, Server

PRIMARY_PORT, SECONDARY_PORT, REALTIME_PORT = 30001, 30002, 30003
REALTIME_DOUBLES = 139  # e-Series 5.x: 1116 bytes; CB3 3.5+: 138 doubles, 1108 bytes
ROBOT_STATE, ROBOT_MESSAGE = 16, 20
MSG_TEXT, MSG_KEY, MSG_RUNTIME_EXCEPTION = 0, 7, 10
_MODE_DATA = struct.Struct(">IBQ???????BBdddB")


class ScriptIntake:
    """Splits a byte stream into programs."""

    def __init__(self, ctl: EmulatedController, source: str) -> None:
        self.ctl, self.source = ctl, source
        self._buf = b""
        self._program: list[str] | None = None

    def feed(self, data: bytes) -> None:
        self._buf += data
        while b"\n" in self._buf:
            raw, self._buf = self._buf.split(b"\n", 1)
            line = raw.decode("utf-8", "replace").rstrip("\r")
            if self._program is not None:
                self._program.append(line)
                if line.rstrip() == "end":
                    self.ctl.submit_program("\n".join(self._program) + "\n", self.source)
                    self._program = None
            elif line.startswith(("def ", "sec ")):
                self._program = [line]
            elif line.strip():
                self.ctl.submit_program(line + "\n", self.source)


class ScriptServers:
    """The three script ports of one controller."""

    def __init__(self, ctl: EmulatedController, host: str, ports: tuple[int, int, int]) -> None:
        self.ctl = ctl
        self.primary = Server("primary", host, ports[0], lambda c: self._handle(c, "30001", True))
        self.secondary = Server("secondary", host, ports[1], lambda c: self._handle(c, "30002", True))
        self.realtime = Server("realtime", host, ports[2], lambda c: self._handle(c, "30003", False))
        self._message_seq = 0

    @property
    def ports(self) -> tuple[int, int, int]:
        return self.primary.port, self.secondary.port, self.realtime.port

    def start(self) -> None:
        for s in (self.primary, self.secondary, self.realtime):
            s.start()

    def close(self) -> None:
        for s in (self.primary, self.secondary, self.realtime):
            s.close()

    def _handle(self, client: Client, source: str, state_stream: bool) -> None:
        intake = ScriptIntake(self.ctl, source)
        if state_stream:
            client.send(_message(Message(f"URControl {'.'.join(map(str, (5, 11, 0)))}", 3, "Controller"),
                                 MSG_TEXT))
        while not client.closed:
            try:
                chunk = client.sock.recv(65536)
            except TimeoutError:
                continue
            if not chunk:
                return
            intake.feed(chunk)

    def publish(self, snap: Snapshot, latency_s: float = 0.0) -> None:
        """Realtime packet every cycle; robot state at 10 Hz and new messages on 30001/30002."""
        realtime = self.realtime.live_clients()
        packet = realtime_packet(snap, 139 if self.ctl.version[0] >= 5 else 138) if realtime else b""
        for c in realtime:
            c.latency_s = latency_s
            c.flush_delayed()
            c.send(packet)
        every = max(1, round(self.ctl.settings.frequency_hz / 10))
        self._message_seq, messages = self.ctl.messages_since(self._message_seq)
        if snap.cycle % every and not messages:
            return
        out = b"".join(_message(m, _kind(m)) for m in messages)
        if snap.cycle % every == 0:
            out += robot_state_message(self.ctl, snap)
        for c in self.primary.live_clients() + self.secondary.live_clients():
            c.send(out)


def _kind(m: Message) -> int:
    if m.source == "Program" and m.text.startswith("PROGRAM_"):
        return MSG_KEY
    if m.source in ("Compiler", "Runtime"):
        return MSG_RUNTIME_EXCEPTION
    return MSG_TEXT


def _message(m: Message, kind: int) -> bytes:
    """A ROBOT_MESSAGE (type 20): ``>iB`` header, ``>QbB`` timestamp/source/type, body."""
    text = m.text.encode("utf-8", "replace")
    head = struct.pack(">QbB", int(m.time_s * 1e6), -2, kind)
    if kind == MSG_KEY:
        title = text.split(b" ", 1)[0][:255]
        body = struct.pack(">iIB", 0, 0, len(title)) + title + text
    elif kind == MSG_RUNTIME_EXCEPTION:
        line = 0
        if b"line " in text:
            digits = text.split(b"line ", 1)[1].split(b":", 1)[0]
            line = int(digits) if digits.isdigit() else 0
        body = struct.pack(">ii", line, 0) + text
    else:
        body = text
    payload = head + body
    return struct.pack(">iB", len(payload) + 5, ROBOT_MESSAGE) + payload


def robot_state_message(ctl: EmulatedController, snap: Snapshot) -> bytes:
    """A ROBOT_STATE (type 16) with its RobotModeData sub-package."""
    v = snap.values
    mode = _MODE_DATA.pack(_MODE_DATA.size, 0, int(snap.time_s * 1e6), True, True, ctl.powered, ctl.estop,
                           v["safety_mode"] == 3, ctl.program_running, False, v["robot_mode"], 0, 1.0, 1.0,
                           1.0, 0)
    return struct.pack(">iB", len(mode) + 5, ROBOT_STATE) + mode


def realtime_packet(snap: Snapshot, doubles: int = REALTIME_DOUBLES) -> bytes:
    """The 30003 packet: ``>i`` length, then 139 doubles (e-Series 5.x: 1116 bytes) or 138
    (CB3 3.5+: 1108 bytes, no safety_status)."""
    v = snap.values
    d = np.zeros(139)
    d[0] = snap.time_s
    d[1:7] = v["target_q"]
    d[7:13] = v["target_qd"]
    d[31:37] = v["actual_q"]
    d[37:43] = v["actual_qd"]
    d[55:61] = v["actual_TCP_pose"]
    d[61:67] = v["actual_TCP_speed"]
    d[67:73] = v["actual_TCP_force"]
    d[73:79] = v["target_TCP_pose"]
    d[86:92] = v["joint_temperatures"]
    d[92] = snap.time_s
    d[94] = v["robot_mode"]
    d[95:101] = v["joint_mode"]
    d[101] = v["safety_mode"]
    d[117] = v["speed_scaling"]
    d[121] = v["actual_main_voltage"]
    d[122] = v["actual_robot_voltage"]
    d[131] = 2.0 if v["runtime_state"] == 2 else 1.0
    d[138] = v["safety_status"]
    return struct.pack(f">i{doubles}d", 4 + 8 * doubles, *d[:doubles].tolist())
