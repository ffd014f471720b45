"""Ports 30001/30002 on the driver side: send the control script (once per start), and read
the controller's robot messages (text, program started/stopped, runtime exceptions and
compile errors) from the primary stream in a background thread."""

from __future__ import annotations

import collections
import socket
import struct
import threading

from hardware.errors import HardwareFault

ROBOT_MESSAGE = 20
_KINDS = {0: "text", 7: "key", 10: "runtime exception", 6: "error code"}


def send_script(host: str, port: int, program: str, timeout_s: float = 2.0) -> None:
    """Send one program over the secondary interface (blocks at most ``timeout_s``)."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s) as sock:
            sock.sendall(program.encode("ascii"))
    except OSError as exc:
        raise HardwareFault(f"cannot send the control script to {host}:{port}: {exc}") from None


class MessageReader:
    """Reads ROBOT_MESSAGE packages of the primary interface into ``messages`` (bounded)."""

    def __init__(self, host: str, port: int, timeout_s: float = 2.0) -> None:
        self.messages: collections.deque[tuple[str, str]] = collections.deque(maxlen=200)
        self._stop = threading.Event()
        self.error = ""
        try:
            self.sock = socket.create_connection((host, port), timeout=timeout_s)
        except OSError as exc:
            raise HardwareFault(f"primary interface: cannot connect to {host}:{port}: {exc}") from None
        self.sock.settimeout(0.5)
        self._thread = threading.Thread(target=self._run, name="ur-primary-messages", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        buf = b""
        while not self._stop.is_set():
            try:
                chunk = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError as exc:
                self.error = str(exc)
                return
            if not chunk:
                self.error = "the controller closed the primary interface"
                return
            buf += chunk
            while len(buf) >= 5:
                size, kind = struct.unpack(">iB", buf[:5])
                if size < 5 or size > 1 << 20:
                    self.error = f"malformed primary package (size {size})"
                    return
                if len(buf) < size:
                    break
                body, buf = buf[5:size], buf[size:]
                if kind == ROBOT_MESSAGE and len(body) >= 10:
                    self._message(body)

    def _message(self, body: bytes) -> None:
        sub = body[9]
        rest = body[10:]
        if sub == 7 and len(rest) >= 9:  # key: code, argument, title
            n = rest[8]
            rest = rest[9 + n:]
        elif sub == 10 and len(rest) >= 8:  # runtime exception: line, column
            rest = rest[8:]
        self.messages.append((_KINDS.get(sub, str(sub)), rest.decode("utf-8", "replace")))

    def close(self) -> None:
        self._stop.set()
        try:
            self.sock.close()
        except OSError:
            pass
        self._thread.join(timeout=1.0)
