"""The link process (see :mod:`hardware.ur.link`): RTDE in, one command frame out per package.

Runs with SCHED_FIFO when allowed and a frozen garbage collector; never imports the executive.
Messages to the driver: ``("ready", version, reverse_port, scheduling)``, ``("attached",)``,
``("lost", text)``, ``("fault", text)``; each package goes into shared memory plus a one-byte
tick (a raw write on the tick pipe). From the driver: ``("frame", bytes, motion, urgent)``,
``("accept",)``, ``("detach",)``, ``("alive",)``, ``("watch", tick_s, force_n, torque_nm)``,
``("stop",)``. The driver is ticked for packages with news (status, safety, the script's
registers), a wrench over its watch levels (checked on every package), and at least one per
``tick_s`` (the robot asks for ``MOTION_TICK_S`` during a motion, ``HEARTBEAT_S`` at rest, 0 for
every package) unless a reader of the state (``Link.refresh``) had the driver's checks run on a
package that recent (the driver writes its reception time in ``meta[CHECKED_SLOT]``); the
newest package is always in shared memory.
The script gets one keepalive per package, and every command frame the moment it arrives: the
script drains what arrived before its cycle, so a command reaches the arm in the next control
cycle.
"""

from __future__ import annotations

import collections
import math
import os
import select
import socket
import struct
import time
from typing import Any

from hardware.errors import HardwareFault
from hardware.processes import settle_helper_signals
from hardware.ur import frames as fr
from hardware.ur import rtde_types as rt
from hardware.ur.link import CHECKED_SLOT, DRIVER_SILENCE_S, NEWS, RAW_WRENCH, LinkSpec, write_package
from hardware.ur.realtime import make_current_thread_realtime, quiet_garbage_collector
from hardware.ur.rtde_client import RtdeClient, RtdeProtocolError, RtdeTimeout

_TIMESTAMP = struct.Struct(">d")
_WRENCH = struct.Struct(">6d")


def _field_slices(names: list[str], types: list[str]) -> dict[str, slice]:
    """Byte range of every field in a packed package of the recipe (names, types)."""
    out, at = {}, 0
    for name, t in zip(names, types, strict=True):
        size = struct.calcsize(">" + rt.TYPE_FORMATS[t])
        out[name] = slice(at, at + size)
        at += size
    return out


def run_link(conn: Any, ticks: Any, meta: Any, raw: Any, spec: LinkSpec) -> None:
    """The link process's main function. Returns when told to stop or on a fault."""
    settle_helper_signals()
    scheduling = make_current_thread_realtime(spec.rt_priority)
    parent = os.getppid()
    rtde = RtdeClient(spec.ip, spec.rtde_port, spec.timeout_s)
    listener: socket.socket | None = None
    try:
        version = rtde.connect()
        types = rtde.setup_outputs(list(spec.outputs), spec.frequency_hz)
        if spec.outputs[0] != "timestamp":
            raise HardwareFault("the link's recipe must start with timestamp")
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            listener.bind((spec.pc_address, spec.reverse_port))
        except OSError as exc:
            raise HardwareFault(f"cannot listen for the control script on {spec.pc_address}:{spec.reverse_port}: "
                                f"{exc}") from None
        listener.listen(1)
        listener.setblocking(False)
        quiet_garbage_collector()
        rtde.start()
        conn.send(("ready", (version.major, version.minor, version.bugfix, version.build),
                   int(listener.getsockname()[1]), scheduling, types))
        os.set_blocking(ticks.fileno(), False)  # never wait for the driver process (raw one-byte writes)
        _loop(conn, ticks, meta, raw, spec, rtde, listener, parent)
    except (HardwareFault, RtdeProtocolError) as exc:
        _report(conn, str(exc))
    except Exception as exc:  # never die silently
        _report(conn, f"link process error: {type(exc).__name__}: {exc}")
    finally:
        rtde.close()
        if listener is not None:
            listener.close()


def _report(conn: Any, text: str) -> None:
    try:
        conn.send(("fault", text))
    except (OSError, ValueError):
        pass


def _loop(conn: Any, ticks: Any, meta: Any, raw: Any, spec: LinkSpec, rtde: RtdeClient,
          listener: socket.socket, parent: int) -> None:
    _Loop(conn, ticks, meta, raw, spec, rtde, listener, parent).run()


class _Loop:
    """The link process's state and its one loop: wait for an RTDE package or a driver message,
    whichever comes first (one ``poll`` on both). A package is copied to shared memory, the
    driver is ticked and the script gets its keepalive; a command frame from the driver goes to
    the script at once (the script drains every frame that arrived before its cycle, so a
    command reaches the arm in the next controller cycle, not one package later)."""

    def __init__(self, conn: Any, ticks: Any, meta: Any, raw: Any, spec: LinkSpec, rtde: RtdeClient,
                 listener: socket.socket, parent: int) -> None:
        self.conn, self.meta, self.raw, self.spec, self.rtde = conn, meta, raw, spec, rtde
        self.listener, self.parent = listener, parent
        self.ticks_fd = ticks.fileno()
        self.period = 1.0 / spec.frequency_hz
        self.stale_s = (spec.max_missed + 1) * self.period
        self.queue: collections.deque[tuple[bytes, bool]] = collections.deque()  # while no script is connected
        self.sock: socket.socket | None = None
        self.accepting = False
        self.last_seq = 0
        self._keepalive = (-1, b"")
        self.last_t: float | None = None
        self.last_rx: float | None = None
        self.driver_seen = time.monotonic()
        self.packets = self.missed_total = self.frames = 0
        self.max_gap = 0.0
        # which packages wake the driver: all while it asks ("dense": a motion runs), else those
        # with news (status, safety, registers), a wrench over its watch levels, and a heartbeat
        self.tick_s = 0.0  # at least one package per tick_s wakes the driver (0: every one)
        self.watch_force_n = self.watch_torque_nm = 0.0
        self.last_tick_s = 0.0
        self.last_news = b""
        fields = _field_slices(list(spec.outputs), rtde.types)
        if list(spec.outputs[-len(NEWS):]) != NEWS:
            raise HardwareFault("the link's recipe must end with the news fields")
        self.news_at = fields[NEWS[0]].start
        self.wrench_at = fields[RAW_WRENCH if RAW_WRENCH in spec.outputs else "actual_TCP_force"].start

    def run(self) -> None:
        poller = select.poll()
        rtde_fd, conn_fd = self.rtde.fileno(), self.conn.fileno()
        poller.register(rtde_fd, select.POLLIN)
        poller.register(conn_fd, select.POLLIN)
        due = time.monotonic() + self.stale_s
        while True:
            if self.rtde.buffered():
                ready = {rtde_fd}
            else:
                wait_ms = max(0.0, (due - time.monotonic()) * 1000.0)
                ready = {fd for fd, _ in poller.poll(math.ceil(wait_ms))}
            if conn_fd in ready and self._messages():
                return
            if rtde_fd in ready:
                self._package()
                due = time.monotonic() + self.stale_s
            elif not ready and time.monotonic() >= due:
                self._stop_robot()
                raise HardwareFault(f"RTDE: no state from the controller for {self.stale_s * 1000:.0f} ms (more "
                                    f"than {self.spec.max_missed} missing periods of {self.period * 1000:.0f} ms)")

    # ------------------------------------------------------------------ RTDE in
    def _package(self) -> None:
        try:
            payload = self.rtde.receive_raw(self.stale_s)
        except RtdeTimeout:  # a package cut short
            self._stop_robot()
            raise HardwareFault(f"RTDE: no state from the controller for {self.stale_s * 1000:.0f} ms (a package "
                                "cut short)") from None
        except HardwareFault:  # RtdeProtocolError (malformed), a closed connection
            self._stop_robot()
            raise
        now = time.monotonic()
        self.packets += 1
        (t,) = _TIMESTAMP.unpack_from(payload, 0)
        if self.last_t is not None:
            missed = round((t - self.last_t) / self.period) - 1
            if missed > 0:
                self.missed_total += missed
            if missed > self.spec.max_missed:
                self._stop_robot()
                raise HardwareFault(f"RTDE: {missed} controller periods missing between packages "
                                    f"(controller time {self.last_t:.3f} -> {t:.3f} s)")
        if self.last_rx is not None:
            self.max_gap = max(self.max_gap, now - self.last_rx)
        self.last_t, self.last_rx = t, now
        write_package(self.meta, self.raw, payload, now, (self.packets, self.missed_total, self.max_gap, self.frames))
        if self._wakes_driver(payload, now):
            try:
                os.write(self.ticks_fd, b"s")
            except (BlockingIOError, InterruptedError):
                pass  # the driver is behind: it reads the newest package when it catches up
        if self.accepting and self.sock is None:
            self._accept()
        if now - self.driver_seen > DRIVER_SILENCE_S or os.getppid() != self.parent:
            if self.sock is not None:  # the driver hangs: stop keeping the arm alive, it brakes by itself
                self.sock.close()
                self.sock = None
            raise HardwareFault(f"the driver process did not answer for {DRIVER_SILENCE_S * 1000:.0f} ms: "
                                "stopped sending, the control script brakes the arm")
        if self.sock is not None:
            self._send(self.queue.popleft()[0] if self.queue else self._idle())

    def _wakes_driver(self, payload: bytes, now: float) -> bool:
        news = payload[self.news_at:]
        # timed wake-ups only when no reader's refresh() had the checks run on a package this recent
        wake = news != self.last_news or now - max(self.last_tick_s, self.meta[CHECKED_SLOT]) >= self.tick_s
        if not wake:
            fx, fy, fz, mx, my, mz = _WRENCH.unpack_from(payload, self.wrench_at)
            wake = (fx * fx + fy * fy + fz * fz > self.watch_force_n ** 2
                    or mx * mx + my * my + mz * mz > self.watch_torque_nm ** 2)
        if wake:
            self.last_news, self.last_tick_s = news, now
        return wake

    def _idle(self) -> bytes:
        if self._keepalive[0] != self.last_seq:
            self._keepalive = (self.last_seq, fr.encode(self.spec.receive_timeout_ms, self.last_seq, fr.Mode.IDLE))
        return self._keepalive[1]

    # ------------------------------------------------------------------ the driver
    def _messages(self) -> bool:
        """Handle every message the driver sent; True when told to stop."""
        self.driver_seen = time.monotonic()
        while self.conn.poll():
            msg = self.conn.recv()
            if msg[0] == "frame":
                _, frame, motion, urgent = msg
                if self.sock is not None:
                    self._send(frame)
                    continue
                if motion:  # a new motion replaces motions not sent yet
                    self.queue = collections.deque(f for f in self.queue if not f[1])
                if urgent:
                    self.queue.appendleft((frame, motion))
                else:
                    self.queue.append((frame, motion))
            elif msg[0] == "watch":
                _, self.tick_s, self.watch_force_n, self.watch_torque_nm = msg
            elif msg[0] in ("accept", "detach"):
                self.accepting, self.queue = msg[0] == "accept", collections.deque()
                if self.sock is not None:
                    self.sock.close()
                    self.sock = None
            elif msg[0] == "stop":
                if self.sock is not None:
                    self.sock.close()
                return True
        return False

    # ------------------------------------------------------------------ the control script
    def _accept(self) -> None:
        try:
            new, (peer, _) = self.listener.accept()
        except BlockingIOError:
            return
        if peer != self.spec.ip:  # only the configured controller may take the channel
            new.close()
            return
        new.setblocking(True)
        new.settimeout(self.spec.timeout_s)
        new.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock, self.accepting = new, False
        self.conn.send(("attached",))

    def _send(self, frame: bytes) -> None:
        assert self.sock is not None
        self.last_seq = int.from_bytes(frame[4:8], "big", signed=True)
        try:
            self.sock.sendall(frame)
            self.frames += 1
        except OSError as exc:  # the script ended (e.g. a protective stop) or the network dropped
            self.sock.close()
            self.sock = None
            self.conn.send(("lost", f"command channel to the control script lost ({exc}); "
                                    "the robot brakes by its receive timeout"))

    def _stop_robot(self) -> None:
        _stop_robot(self.sock, self.spec, self.last_seq)


def _stop_robot(sock: socket.socket | None, spec: LinkSpec, last_seq: int) -> None:
    """A last stop frame while the channel lives (the script then brakes by its timeout)."""
    if sock is None:
        return
    try:
        sock.sendall(fr.encode(spec.receive_timeout_ms, last_seq + 1, fr.Mode.STOP, [spec.stop_decel_mps2, 3.0]))
    except OSError:
        pass
