"""TCP plumbing of the emulator: a listening server with one handler thread per client, and
a client connection the real-time loop writes to without ever blocking (a bounded backlog;
a client that cannot keep up is dropped, as a controller drops a reader that stalls) with
optional added latency."""

from __future__ import annotations

import collections
import socket
import threading
import time
from collections.abc import Callable

MAX_BACKLOG_BYTES = 4 << 20


class Client:
    """One connected client. ``send`` is non-blocking and thread-safe."""

    def __init__(self, sock: socket.socket, address: tuple[str, int]) -> None:
        self.sock, self.address = sock, address
        self.closed = False
        self._lock = threading.Lock()
        self._pending = bytearray()
        self._delayed: collections.deque[tuple[float, bytes]] = collections.deque()
        self.latency_s = 0.0
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def send(self, data: bytes) -> None:
        if self.closed:
            return
        if self.latency_s > 0:
            with self._lock:
                self._delayed.append((time.monotonic() + self.latency_s, data))
            return
        self._write(data)

    def flush_delayed(self) -> None:
        """Send delayed data that is due (called every cycle by the real-time loop)."""
        if not self._delayed:
            return
        now = time.monotonic()
        while True:
            with self._lock:
                if not self._delayed or self._delayed[0][0] > now:
                    return
                data = self._delayed.popleft()[1]
            self._write(data)

    def _write(self, data: bytes) -> None:
        with self._lock:
            self._pending += data
            try:
                sent = self.sock.send(self._pending, socket.MSG_DONTWAIT)
            except (BlockingIOError, InterruptedError):
                sent = 0
            except OSError:
                self._close_locked()
                return
            del self._pending[:sent]
            if len(self._pending) > MAX_BACKLOG_BYTES:
                self._close_locked()

    def recv_exact(self, n: int) -> bytes:
        """Read exactly ``n`` bytes (blocking, 1 s poll); b'' when the peer closed."""
        buf = bytearray()
        while len(buf) < n:
            if self.closed:
                return b""
            try:
                chunk = self.sock.recv(n - len(buf))
            except TimeoutError:
                continue
            except OSError:
                return b""
            if not chunk:
                return b""
            buf += chunk
        return bytes(buf)

    def close(self) -> None:
        with self._lock:
            self._close_locked()

    def _close_locked(self) -> None:
        if not self.closed:
            self.closed = True
            try:
                self.sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            self.sock.close()


class Server:
    """Listens on ``(host, port)`` (0: an ephemeral port, see ``port``) and runs
    ``handler(client)`` in a thread per connection."""

    def __init__(self, name: str, host: str, port: int, handler: Callable[[Client], None]) -> None:
        self.name, self.handler = name, handler
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, port))
        self.sock.listen(8)
        self.sock.settimeout(0.2)
        self.port = int(self.sock.getsockname()[1])
        self.clients: list[Client] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._accept, name=f"ur-emulator-{name}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                sock, addr = self.sock.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            sock.settimeout(1.0)
            client = Client(sock, addr)
            with self._lock:
                self.clients = [c for c in self.clients if not c.closed] + [client]
            threading.Thread(target=self._serve, args=(client,), name=f"ur-emulator-{self.name}-client",
                             daemon=True).start()

    def _serve(self, client: Client) -> None:
        try:
            self.handler(client)
        except OSError:
            pass
        finally:
            client.close()

    def live_clients(self) -> list[Client]:
        with self._lock:
            return [c for c in self.clients if not c.closed]

    def drop_all(self) -> int:
        """Close every client connection (the 'drop' fault); returns how many."""
        clients = self.live_clients()
        for c in clients:
            c.close()
        return len(clients)

    def close(self) -> None:
        self._stop.set()
        self.drop_all()
        try:
            self.sock.close()
        except OSError:
            pass
        self._thread.join(timeout=1.0)
