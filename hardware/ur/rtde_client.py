"""RTDE client of the driver (protocol version 2, port 30004). Every call has a timeout.

Handshake: ``V`` (version 2) -> ``v`` (controller version) -> ``O`` (output recipe at the
controller rate; a ``NOT_FOUND`` raises :class:`ConfigError` naming the variable) -> ``S``.
Then :meth:`RtdeClient.receive` returns one data package; anything else on the wire that is
not a well-formed package of the recipe raises :class:`RtdeProtocolError`.
"""

from __future__ import annotations

import socket
import struct
from dataclasses import dataclass

from hardware.errors import ConfigError, HardwareFault
from hardware.ur import rtde_types as rt


class RtdeProtocolError(HardwareFault):
    """The controller sent something that is not a well-formed RTDE package."""


class RtdeTimeout(HardwareFault):
    """No package within the timeout."""


@dataclass(frozen=True)
class ControllerVersion:
    major: int
    minor: int
    bugfix: int
    build: int

    @property
    def e_series(self) -> bool:
        return self.major >= 5

    def at_least(self, major: int, minor: int) -> bool:
        return (self.major, self.minor) >= (major, minor)

    def __str__(self) -> str:
        return f"{self.major}.{self.minor}.{self.bugfix}.{self.build}"


class RtdeClient:
    """One RTDE connection to ``host:port``. Blocking calls wait at most ``timeout_s``."""

    def __init__(self, host: str, port: int = rt.RTDE_PORT, timeout_s: float = 2.0) -> None:
        self.host, self.port, self.timeout_s = host, port, timeout_s
        self.sock: socket.socket | None = None
        self.version: ControllerVersion | None = None
        self.names: list[str] = []
        self.types: list[str] = []
        self.recipe_id = 0
        self._packer: struct.Struct | None = None
        self._buf = bytearray()
        self._timeout_set: float | None = None
        self.messages: list[str] = []

    def connect(self) -> ControllerVersion:
        try:
            self.sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise HardwareFault(f"RTDE: cannot connect to {self.host}:{self.port}: {exc}") from None
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        (ok,) = struct.unpack(">B", self._request(rt.REQUEST_PROTOCOL_VERSION, struct.pack(">H", 2))[:1])
        if not ok:
            raise HardwareFault("RTDE: the controller refused protocol version 2 (needs CB3 3.5+ or e-Series)")
        self.version = ControllerVersion(*struct.unpack(">IIII", self._request(rt.GET_URCONTROL_VERSION)[:16]))
        return self.version

    def setup_outputs(self, names: list[str], frequency_hz: float) -> list[str]:
        """Ask for ``names`` at ``frequency_hz``; returns their types. Raises ConfigError
        naming every variable the controller does not have."""
        payload = struct.pack(">d", frequency_hz) + ",".join(names).encode("ascii")
        reply = self._request(rt.CONTROL_PACKAGE_SETUP_OUTPUTS, payload)
        rid, types = reply[0], reply[1:].decode("ascii", "replace").split(",")
        missing = [n for n, t in zip(names, types, strict=False) if t == rt.NOT_FOUND]
        if missing or len(types) != len(names):
            version = f" (controller {self.version})" if self.version else ""
            raise ConfigError(f"RTDE: the controller does not have the output variable(s) "
                              f"{', '.join(missing) or '?'}{version} (NOT_FOUND)")
        bad = [t for t in types if t not in rt.TYPE_FORMATS]
        if bad or rid == 0:
            raise RtdeProtocolError(f"RTDE: output recipe refused (id {rid}, types {','.join(types)})")
        self.names, self.types, self.recipe_id = names, types, rid
        self._packer = rt.struct_of(types)
        return types

    def start(self) -> None:
        if not self._request(rt.CONTROL_PACKAGE_START)[:1] == b"\x01":
            raise HardwareFault("RTDE: the controller refused to start the data stream")

    def receive(self, timeout_s: float) -> dict[str, object]:
        """The next data package as {name: value} (blocks at most ``timeout_s``; raises
        RtdeTimeout). Text messages met on the way are kept in ``messages``."""
        assert self._packer is not None
        values = rt.unflatten(self.types, self._packer.unpack(self.receive_raw(timeout_s)))
        return dict(zip(self.names, values, strict=True))

    def receive_raw(self, timeout_s: float) -> bytes:
        """The next data package's packed values (after the recipe id), size checked."""
        assert self._packer is not None
        while True:
            cmd, payload = self._next_package(timeout_s)
            if cmd == rt.DATA_PACKAGE:
                if not payload or payload[0] != self.recipe_id or len(payload) - 1 != self._packer.size:
                    raise RtdeProtocolError(
                        f"RTDE: malformed data package (recipe {payload[0] if payload else '-'}, "
                        f"{len(payload) - 1} bytes; expected recipe {self.recipe_id}, {self._packer.size} bytes)")
                return payload[1:]
            if cmd == rt.TEXT_MESSAGE:
                self.messages.append(_text_message(payload))
                continue
            raise RtdeProtocolError(f"RTDE: unexpected package {cmd} while streaming")

    def buffered(self) -> bool:
        """Whether a whole package is already in the receive buffer (so a ``poll`` on the
        socket would not say so)."""
        if len(self._buf) < 3:
            return False
        size, _ = rt.HEADER.unpack_from(self._buf, 0)
        return len(self._buf) >= size

    def fileno(self) -> int:
        assert self.sock is not None
        return self.sock.fileno()

    def close(self) -> None:
        if self.sock is not None:
            try:
                self.sock.close()
            except OSError:
                pass
            self.sock = None

    # ------------------------------------------------------------------ wire
    def _request(self, cmd: int, payload: bytes = b"") -> bytes:
        assert self.sock is not None
        try:
            self.sock.sendall(rt.pack(cmd, payload))
        except OSError as exc:
            raise HardwareFault(f"RTDE: send failed: {exc}") from None
        while True:
            got, reply = self._next_package(self.timeout_s)
            if got == cmd:
                return reply
            if got != rt.TEXT_MESSAGE:
                raise RtdeProtocolError(f"RTDE: expected the reply to '{chr(cmd)}', got package {got}")
            self.messages.append(_text_message(reply))

    def _next_package(self, timeout_s: float) -> tuple[int, bytes]:
        buf = self._buf
        while True:  # one recv per package in the usual case: the header and body come together
            if len(buf) >= 3:
                size, cmd = rt.HEADER.unpack_from(buf, 0)
                if size < 3 or cmd not in rt.COMMANDS:
                    raise RtdeProtocolError(f"RTDE: malformed package header (size {size}, command {cmd})")
                if len(buf) >= size:
                    payload = bytes(buf[3:size])
                    del buf[:size]
                    return cmd, payload
            self._fill(timeout_s)

    def _read(self, n: int, timeout_s: float) -> bytes:
        while len(self._buf) < n:
            self._fill(timeout_s)
        out = bytes(self._buf[:n])
        del self._buf[:n]
        return out

    def _fill(self, timeout_s: float) -> None:
        assert self.sock is not None
        if timeout_s != self._timeout_set:
            self.sock.settimeout(timeout_s)
            self._timeout_set = timeout_s
        try:
            chunk = self.sock.recv(65536)
        except TimeoutError:
            raise RtdeTimeout(f"RTDE: no data for {timeout_s * 1000:.0f} ms") from None
        except OSError as exc:
            raise HardwareFault(f"RTDE: connection error: {exc}") from None
        if not chunk:
            raise HardwareFault("RTDE: the controller closed the connection")
        self._buf += chunk


def _text_message(payload: bytes) -> str:
    try:
        n = payload[0]
        msg = payload[1:1 + n].decode("utf-8", "replace")
        m = payload[1 + n]
        src = payload[2 + n:2 + n + m].decode("utf-8", "replace")
        return f"{src}: {msg}"
    except IndexError:
        return payload.decode("utf-8", "replace")
