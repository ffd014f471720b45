"""The link process (see :mod:`hardware.ur.link`): RTDE in, one command frame out per package.

Runs with SCHED_FIFO when allowed and a frozen garbage collector; never imports the executive.
Messages to the driver: ``("ready", version, reverse_port, scheduling)``, ``("attached",)``,
``("lost", text)``, ``("fault", text)``; each package goes into shared memory plus a one-byte
tick. From the driver: ``("frame", bytes, motion, urgent)``, ``("accept",)``, ``("detach",)``,
``("alive",)``, ``("stop",)``. Frames that arrive while a package is awaited are sent with the
answer to that package: a command reaches the script in the next control cycle.
"""

from __future__ import annotations

import collections
import os
import socket
import struct
import time
from typing import Any

from hardware.errors import HardwareFault
from hardware.ur import frames as fr
from hardware.ur.link import DRIVER_SILENCE_S, LinkSpec, write_package
from hardware.ur.realtime import make_current_thread_realtime, quiet_garbage_collector
from hardware.ur.rtde_client import RtdeClient, RtdeProtocolError, RtdeTimeout

_TIMESTAMP = struct.Struct(">d")


def run_link(conn: Any, ticks: Any, meta: Any, raw: Any, spec: LinkSpec) -> None:
    """The link process's main function. Returns when told to stop or on a fault."""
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
        os.set_blocking(ticks.fileno(), False)  # never wait for the driver process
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
    period = 1.0 / spec.frequency_hz
    stale_s = (spec.max_missed + 1) * period
    queue: collections.deque[tuple[bytes, bool]] = collections.deque()
    sock: socket.socket | None = None
    accepting = False
    last_seq = 0
    last_t: float | None = None
    last_rx: float | None = None
    driver_seen = time.monotonic()
    packets = missed_total = frames = 0
    max_gap = 0.0
    while True:
        try:
            payload = rtde.receive_raw(stale_s)
        except RtdeTimeout:
            _stop_robot(sock, spec, last_seq)
            raise HardwareFault(f"RTDE: no state from the controller for {stale_s * 1000:.0f} ms (more than "
                                f"{spec.max_missed} missing periods of {period * 1000:.0f} ms)") from None
        except HardwareFault:
            _stop_robot(sock, spec, last_seq)
            raise
        now = time.monotonic()
        packets += 1
        (t,) = _TIMESTAMP.unpack_from(payload, 0)
        if last_t is not None:
            missed = round((t - last_t) / period) - 1
            if missed > 0:
                missed_total += missed
            if missed > spec.max_missed:
                _stop_robot(sock, spec, last_seq)
                raise HardwareFault(f"RTDE: {missed} controller periods missing between packages "
                                    f"(controller time {last_t:.3f} -> {t:.3f} s)")
        if last_rx is not None:
            max_gap = max(max_gap, now - last_rx)
        last_t, last_rx = t, now
        write_package(meta, raw, payload, now, (packets, missed_total, max_gap, frames))
        try:
            ticks.send_bytes(b"s")
        except (BlockingIOError, InterruptedError):
            pass  # the driver is behind: it reads the newest package when it catches up
        # commands that came while waiting for this package go out with the answer to it
        while conn.poll():
            msg = conn.recv()
            driver_seen = now
            if msg[0] == "frame":
                _, frame, motion, urgent = msg
                if motion:  # a new motion replaces motions not sent yet
                    queue = collections.deque(f for f in queue if not f[1])
                if urgent:
                    queue.appendleft((frame, motion))
                else:
                    queue.append((frame, motion))
            elif msg[0] == "accept":
                accepting, queue = True, collections.deque()
                if sock is not None:
                    sock.close()
                    sock = None
            elif msg[0] == "detach":
                accepting, queue = False, collections.deque()
                if sock is not None:
                    sock.close()
                    sock = None
            elif msg[0] == "stop":
                if sock is not None:
                    sock.close()
                return
        if accepting and sock is None:
            try:
                new, (peer, _) = listener.accept()
            except BlockingIOError:
                new = None
            if new is not None:
                if peer != spec.ip:  # only the configured controller may take the channel
                    new.close()
                else:
                    new.setblocking(True)
                    new.settimeout(spec.timeout_s)
                    new.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                    sock, accepting = new, False
                    conn.send(("attached",))
        if now - driver_seen > DRIVER_SILENCE_S or os.getppid() != parent:
            if sock is not None:  # the driver hangs: stop keeping the arm alive, it brakes by itself
                sock.close()
                sock = None
            raise HardwareFault(f"the driver process did not answer for {DRIVER_SILENCE_S * 1000:.0f} ms: "
                                "stopped sending, the control script brakes the arm")
        if sock is None:
            continue
        frame = queue.popleft()[0] if queue else fr.encode(spec.receive_timeout_ms, last_seq, fr.Mode.IDLE)
        last_seq = int.from_bytes(frame[4:8], "big", signed=True)
        try:
            sock.sendall(frame)
            frames += 1
        except OSError as exc:  # the script ended (e.g. a protective stop) or the network dropped
            sock.close()
            sock = None
            conn.send(("lost", f"command channel to the control script lost ({exc}); "
                               "the robot brakes by its receive timeout"))


def _stop_robot(sock: socket.socket | None, spec: LinkSpec, last_seq: int) -> None:
    """A last stop frame while the channel lives (the script then brakes by its timeout)."""
    if sock is None:
        return
    try:
        sock.sendall(fr.encode(spec.receive_timeout_ms, last_seq + 1, fr.Mode.STOP, [spec.stop_decel_mps2, 3.0]))
    except OSError:
        pass
