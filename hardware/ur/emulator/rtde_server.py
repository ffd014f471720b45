"""The emulator's RTDE server (port 30004): protocol versions 1 and 2, ``V v O I S P U``,
real type names, ``NOT_FOUND`` and ``IN_USE``, data packages at the requested frequency.

Each client's requests are answered by its handler thread (one reply per request, nothing
unsolicited before ``S``). :meth:`RtdeServer.publish` is called by the real-time loop after
every controller cycle and sends each started client its recipe when its divider says so.
Fault switches: ``stalled`` (no data packages, the connection stays), ``corrupt_next``
(the next package of every client is malformed).
"""

from __future__ import annotations

import struct
import threading
from dataclasses import dataclass, field

from hardware.ur import rtde_types as rt
from hardware.ur.emulator.controller import EmulatedController, Snapshot
from hardware.ur.emulator.net import Client, Server


@dataclass
class _Recipe:
    rid: int
    names: list[str]
    types: list[str]
    packer: struct.Struct
    divider: int = 1


@dataclass
class _Session:
    client: Client
    version: int = 1
    outputs: dict[int, _Recipe] = field(default_factory=dict)
    inputs: dict[int, _Recipe] = field(default_factory=dict)
    started: bool = False
    sent: int = 0


class RtdeServer:
    """RTDE on ``(host, port)`` for one controller."""

    def __init__(self, ctl: EmulatedController, host: str, port: int = rt.RTDE_PORT) -> None:
        self.ctl = ctl
        self.server = Server("rtde", host, port, self._handle)
        self.port = self.server.port
        self.sessions: list[_Session] = []
        self.stalled = False
        self.corrupt_next = False
        self.latency_s = 0.0
        self._lock = threading.Lock()
        self._input_owner: dict[str, int] = {}
        self._next_input_id = 1

    def start(self) -> None:
        self.server.start()

    def close(self) -> None:
        self.server.close()

    # ------------------------------------------------------------------ requests
    def _handle(self, client: Client) -> None:
        session = _Session(client)
        with self._lock:
            self.sessions.append(session)
        try:
            while not client.closed:
                head = client.recv_exact(3)
                if not head:
                    return
                size, cmd = rt.HEADER.unpack(head)
                payload = client.recv_exact(size - 3) if size > 3 else b""
                if size > 3 and not payload:
                    return
                reply = self._answer(session, cmd, payload)
                if reply is not None:
                    client.send(reply)
        finally:
            with self._lock:
                self.sessions.remove(session)
                for name, owner in list(self._input_owner.items()):
                    if owner == id(session):
                        del self._input_owner[name]

    def _answer(self, s: _Session, cmd: int, payload: bytes) -> bytes | None:
        if cmd == rt.REQUEST_PROTOCOL_VERSION:
            (version,) = struct.unpack(">H", payload[:2])
            ok = version in (1, 2)
            if ok:
                s.version = version
            return rt.pack(cmd, struct.pack(">B", int(ok)))
        if cmd == rt.GET_URCONTROL_VERSION:
            return rt.pack(cmd, struct.pack(">IIII", *self.ctl.version))
        if cmd == rt.CONTROL_PACKAGE_SETUP_OUTPUTS:
            freq = 125.0
            if s.version >= 2:
                (freq,) = struct.unpack(">d", payload[:8])
                payload = payload[8:]
            names = [n for n in payload.decode("ascii", "replace").split(",") if n]
            types = [rt.OUTPUTS.get(n, rt.NOT_FOUND) for n in names]
            ok = bool(names) and rt.NOT_FOUND not in types and 0 < freq <= self.ctl.settings.frequency_hz
            rid = len(s.outputs) + 1 if ok else 0
            if ok:
                divider = max(1, round(self.ctl.settings.frequency_hz / freq))
                s.outputs[rid] = _Recipe(rid, names, types, rt.struct_of(types), divider)
            body = ",".join(types).encode()
            return rt.pack(cmd, struct.pack(">B", rid) + body if s.version >= 2 else body)
        if cmd == rt.CONTROL_PACKAGE_SETUP_INPUTS:
            names = [n for n in payload.decode("ascii", "replace").split(",") if n]
            with self._lock:
                types = []
                for n in names:
                    owner = self._input_owner.get(n)
                    types.append(rt.INPUTS.get(n, rt.NOT_FOUND) if owner in (None, id(s)) else rt.IN_USE)
                ok = bool(names) and rt.NOT_FOUND not in types and rt.IN_USE not in types
                rid = 0
                if ok:
                    rid = self._next_input_id
                    self._next_input_id = self._next_input_id % 255 + 1
                    for n in names:
                        self._input_owner[n] = id(s)
                    s.inputs[rid] = _Recipe(rid, names, types, rt.struct_of(types))
            return rt.pack(cmd, struct.pack(">B", rid) + ",".join(types).encode())
        if cmd == rt.CONTROL_PACKAGE_START:
            s.started = bool(s.outputs)
            return rt.pack(cmd, struct.pack(">B", int(s.started)))
        if cmd == rt.CONTROL_PACKAGE_PAUSE:
            s.started = False
            return rt.pack(cmd, struct.pack(">B", 1))
        if cmd == rt.DATA_PACKAGE:
            recipe = s.inputs.get(payload[0]) if payload else None
            if recipe is not None and len(payload) - 1 == recipe.packer.size:
                values = rt.unflatten(recipe.types, recipe.packer.unpack(payload[1:]))
                with self.ctl.lock:
                    self.ctl.input_values.update(zip(recipe.names, values, strict=True))
            return None
        if cmd == rt.TEXT_MESSAGE:
            return None
        return self._text(s, f"unknown RTDE command {cmd}", 1)

    @staticmethod
    def _text(s: _Session, message: str, level: int) -> bytes:
        msg, src = message.encode()[:255], b"RTDE"
        if s.version >= 2:
            return rt.pack(rt.TEXT_MESSAGE, struct.pack(">B", len(msg)) + msg + struct.pack(">B", len(src)) + src
                           + struct.pack(">B", level))
        return rt.pack(rt.TEXT_MESSAGE, msg)

    # ------------------------------------------------------------------ streaming
    def publish(self, snap: Snapshot) -> None:
        """Send every started client its data package if this cycle is one of its."""
        with self._lock:
            sessions = [s for s in self.sessions if s.started and not s.client.closed]
        corrupt, self.corrupt_next = self.corrupt_next, False
        for s in sessions:
            s.client.latency_s = self.latency_s
            s.client.flush_delayed()
            if self.stalled:
                continue
            for recipe in s.outputs.values():
                if snap.cycle % recipe.divider:
                    continue
                values = [snap.get(n, t) for n, t in zip(recipe.names, recipe.types, strict=True)]
                body = recipe.packer.pack(*rt.flatten(recipe.types, values))
                if corrupt:  # a data package one byte short, for an unknown recipe
                    s.client.send(rt.pack(rt.DATA_PACKAGE, struct.pack(">B", 250) + body[:-1]))
                    corrupt = False
                    continue
                s.client.send(rt.pack(rt.DATA_PACKAGE, struct.pack(">B", recipe.rid) + body))
                s.sent += 1
