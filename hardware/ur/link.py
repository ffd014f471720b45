"""The driver's real-time link, in its own process: it owns the RTDE stream and the command
socket, so the executive's work (perception, recording) never delays a keepalive.

The link process receives every RTDE package at the controller rate, answers each with a
keepalive and sends command frames the moment the driver makes them. Every package goes to
shared memory; the driver's thread (:class:`Link`) is woken for every package while a motion
runs, otherwise only for packages with news (status, safety, the script's registers), a wrench
above the watch levels the robot set, or a heartbeat; readers of the state between those
(:meth:`Link.refresh`) take the newest package. Either way the robot's hook (status, force
guard, limits) sees each package it acts on once, in order.
It ends with a fault (reported to the driver) when more than ``max_missed`` periods pass without
a package, a package is malformed, a socket closes, or the driver falls silent for
``DRIVER_SILENCE_S`` (it then stops sending, so the control script's receive timeout brakes the
arm). Before giving up it sends a stop frame if the command channel still lives.
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing as mp
import os
import select
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from hardware.errors import HardwareFault
from hardware.processes import signals_blocked
from hardware.ur import rtde_types as rt

#: the fields whose change wakes the driver (status, safety, the script's registers); last in
#: the recipe, so that the link process compares one byte range per package
NEWS = ["output_double_register_24", "robot_mode", "safety_mode", "safety_status_bits", "runtime_state",
        "robot_status_bits", "output_int_register_24", "output_int_register_25", "output_int_register_26"]
#: what the driver reads from the controller every cycle
OUTPUTS = ["timestamp", "actual_q", "actual_qd", "actual_TCP_pose", "actual_TCP_speed", "actual_TCP_force",
           "target_q", *NEWS]
RAW_WRENCH = "ft_raw_wrench"


def recipe(raw_wrench: bool) -> tuple[str, ...]:
    """The output recipe: :data:`OUTPUTS`, with ``ft_raw_wrench`` before the news fields."""
    head = OUTPUTS[:len(OUTPUTS) - len(NEWS)]
    return (*head, *([RAW_WRENCH] if raw_wrench else []), *NEWS)
#: at rest, without news, the driver still gets a package this often (health counters, liveness), s
HEARTBEAT_S = 0.1
#: during a motion, the driver's checks (braking distance, progress) run on a package at least
#: this often: the link thread is woken for one when no reader's ``state()`` ran them that
#: recently (so a consumer at 125 Hz, every 8 ms, keeps them fresh by itself; without one,
#: every 2nd package at 125 Hz, every 5th at 500 Hz); the force and torque limits and the
#: guard are watched on every package by the link process, s
MOTION_TICK_S = 0.0085
#: the link process stops keeping the arm alive when the driver process says nothing this long
DRIVER_SILENCE_S = 1.0


class Sample(NamedTuple):
    """One controller state (controller clock ``time_s``; ``received_s`` is the PC's
    monotonic clock at reception). Poses and wrenches as UR vectors in base."""

    time_s: float
    received_s: float
    q: np.ndarray
    qd: np.ndarray
    target_q: np.ndarray
    tcp: np.ndarray
    tcp_speed: np.ndarray
    wrench: np.ndarray
    raw_wrench: np.ndarray | None
    robot_mode: int
    safety_mode: int
    safety_bits: int
    runtime_state: int
    robot_bits: int
    ack_seq: int
    done_seq: int
    result: int
    guard_force_n: float


@dataclass
class LinkHealth:
    """Counters of the link (kept by the link process, copied with every package)."""

    packets: int = 0
    missed_periods: int = 0
    max_gap_s: float = 0.0
    frames_sent: int = 0
    ack_latency_s: float = math.nan
    recent_gaps_s: list[float] = field(default_factory=list)


#: shared memory: a seqlock counter and the link's counters (doubles), then the raw package
META_SLOTS = 7  # seq, received_s, packets, missed periods, max gap s, frames sent, checked_s
#: the slot the driver process writes: the reception time (PC monotonic clock, s) of the newest
#: package its hook has checked, by its thread or by a reader's refresh(); the link process
#: skips the timed wake-up while a reader keeps the checks that fresh
CHECKED_SLOT = 6
RAW_BYTES = 4096


def write_package(meta: Any, raw: Any, payload: bytes, received_s: float, counters: tuple[float, ...]) -> None:
    """Copy one package's packed values into shared memory under the seqlock (link process)."""
    meta[0] += 1.0  # odd: writing
    ctypes.memmove(raw, payload, len(payload))
    meta[1] = received_s
    meta[2:6] = counters
    meta[0] += 1.0  # even: done


class Decoder:
    """Packed package bytes -> :class:`Sample`: one ``struct.unpack`` of the recipe and one
    float64 array of every value, the vectors being views of it (the link thread decodes 500
    packages a second; a Python value per field costs several times more)."""

    def __init__(self, types: list[str], names: list[str]) -> None:
        self.packer = rt.struct_of(types)
        self.size = self.packer.size
        self.index: dict[str, Any] = {}  # name -> flat index (int) or slice
        i = 0
        for name, t in zip(names, types, strict=True):
            n = _COUNTS.get(t, 1)
            self.index[name] = i if n == 1 else slice(i, i + n)
            i += n
        self.raw = RAW_WRENCH in names

    def __call__(self, data: bytes, received_s: float) -> Sample:
        flat: tuple[Any, ...] = self.packer.unpack(data)
        arr = np.array(flat, dtype=np.float64)
        ix = self.index
        return Sample(
            flat[ix["timestamp"]], received_s, arr[ix["actual_q"]], arr[ix["actual_qd"]], arr[ix["target_q"]],
            arr[ix["actual_TCP_pose"]], arr[ix["actual_TCP_speed"]], arr[ix["actual_TCP_force"]],
            arr[ix[RAW_WRENCH]] if self.raw else None, flat[ix["robot_mode"]], flat[ix["safety_mode"]],
            flat[ix["safety_status_bits"]], flat[ix["runtime_state"]], flat[ix["robot_status_bits"]],
            flat[ix["output_int_register_24"]], flat[ix["output_int_register_25"]],
            flat[ix["output_int_register_26"]], flat[ix["output_double_register_24"]])


_COUNTS = {"VECTOR3D": 3, "VECTOR6D": 6, "VECTOR6INT32": 6, "VECTOR6UINT32": 6}


def read_package(meta: Any, raw: Any, decode: Decoder) -> tuple[float, Sample, tuple[float, ...]] | None:
    """A consistent copy of the newest package (driver process): (seq, sample, counters), or
    None while it is being written."""
    for _ in range(10):
        seq = meta[0]
        if seq % 2:
            continue
        data = ctypes.string_at(raw, decode.size)
        info = meta[:]
        if meta[0] == seq:
            return seq, decode(data, info[1]), tuple(info[2:6])
    return None


def _drain(fd: int) -> None:
    """Read everything waiting on a non-blocking pipe."""
    try:
        while os.read(fd, 4096):
            pass
    except (BlockingIOError, InterruptedError):
        pass


@dataclass(frozen=True)
class LinkSpec:
    """What the link process needs (plain data: it crosses the process boundary)."""

    ip: str
    rtde_port: int
    frequency_hz: float
    outputs: tuple[str, ...]
    pc_address: str
    reverse_port: int
    max_missed: int
    timeout_s: float
    receive_timeout_ms: int
    stop_decel_mps2: float
    rt_priority: int


class Link:
    """The driver side of the link. ``hook(sample) -> frame | None`` runs in this process's
    link thread for every package; ``on_fault(text)`` once when the link ends."""

    def __init__(self, spec: LinkSpec, hook: Callable[[Sample], bytes | None],
                 on_fault: Callable[[str], None]) -> None:
        self.spec = spec
        self.period_s = 1.0 / spec.frequency_hz
        self.hook, self.on_fault = hook, on_fault
        self.health = LinkHealth()
        self.alive = False
        self.fault = ""
        self.version: tuple[int, int, int, int] | None = None
        self.reverse_port = 0
        self.scheduling = ""
        self.attached = threading.Event()
        self.command_sock: object | None = None  # truthy while the control script is connected
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe(duplex=True)
        self._ticks, child_ticks = ctx.Pipe(duplex=False)
        self._meta = ctx.Array("d", META_SLOTS, lock=False)
        self._raw = ctx.Array("B", RAW_BYTES, lock=False)
        self._types: list[str] = []
        self._decode: Decoder | None = None
        self._deliver_lock = threading.Lock()
        self._delivered = -1.0
        self._watch: tuple[float, float, float] | None = None
        from hardware.ur.link_process import run_link

        self._proc = ctx.Process(target=run_link, args=(child, child_ticks, self._meta, self._raw, spec),
                                 name="ur-link", daemon=True)
        self._send_lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="ur-link-driver", daemon=True)
        self._stop = threading.Event()

    def start(self) -> None:
        """Start the link process and wait until its RTDE stream runs (bounded)."""
        with signals_blocked():  # a terminal's Ctrl-C must not kill it while it starts
            self._proc.start()
        if not self._conn.poll(self.spec.timeout_s + 60.0):  # a spawned interpreter starts in ~1 s, slower when loaded
            self._proc.terminate()
            raise HardwareFault("the link process did not start")
        kind, *rest = self._conn.recv()
        if kind == "fault":
            self._proc.join(timeout=1.0)
            raise HardwareFault(rest[0])
        self.version, self.reverse_port, self.scheduling, self._types = rest[0], rest[1], rest[2], rest[3]
        self._decode = Decoder(self._types, list(self.spec.outputs))
        self.alive = True
        self._thread.start()

    def attach(self, accept: bool) -> None:
        """``True``: accept the control script's connection (from the controller only);
        ``False``: drop the command channel (the script restarts)."""
        self.attached.clear()
        self.command_sock = None
        self._post(("accept" if accept else "detach",))

    def send(self, frame: bytes, motion: bool = False, urgent: bool = False) -> None:
        """Queue a frame in the link process (sent with the answer to the next package; an
        urgent one first; a motion replaces motions not sent yet)."""
        self._post(("frame", frame, motion, urgent))

    def watch(self, tick_s: float, force_n: float, torque_nm: float) -> None:
        """Which packages wake the driver's thread: those with news, a wrench above
        ``force_n`` / ``torque_nm`` (N, N m, norms), and at least one every ``tick_s`` (0: every
        package). Sent to the link process only when it changes."""
        want = (float(tick_s), float(force_n), float(torque_nm))
        if want != self._watch:
            self._watch = want
            self._post(("watch", *want))

    def refresh(self) -> None:
        """Hand the newest package to the hook now if it has not seen it (any thread; used by
        readers of the state between the packages that wake the link thread)."""
        if self._decode is None or not self.alive:
            return
        got = read_package(self._meta, self._raw, self._decode)
        if got is not None:
            self._counters(got[2])
            self._deliver(got[0], got[1])

    def _counters(self, counters: tuple[float, ...]) -> None:
        h = self.health
        h.packets, h.missed_periods, h.max_gap_s, h.frames_sent = (
            int(counters[0]), int(counters[1]), counters[2], int(counters[3]))

    def _deliver(self, seq: float, sample: Sample) -> None:
        with self._deliver_lock:
            if seq <= self._delivered:
                return
            self._delivered = seq
            self.hook(sample)
            self._meta[CHECKED_SLOT] = sample.received_s

    def _post(self, msg: tuple[Any, ...]) -> None:
        with self._send_lock:
            try:
                self._conn.send(msg)
            except (OSError, EOFError, ValueError):
                pass

    def close(self) -> None:
        self._stop.set()
        self._post(("stop",))
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        self._proc.join(timeout=1.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(timeout=1.0)
        self.alive = False

    def _run(self) -> None:
        last_alive = 0.0
        decode = self._decode
        assert decode is not None
        ticks_fd, conn_fd = self._ticks.fileno(), self._conn.fileno()
        os.set_blocking(ticks_fd, False)
        poller = select.poll()  # one poll object for the thread's life: no selector per wake-up
        poller.register(ticks_fd, select.POLLIN)
        poller.register(conn_fd, select.POLLIN)
        try:
            while not self._stop.is_set():
                ready = {fd for fd, _ in poller.poll(100)}
                if ticks_fd in ready:
                    _drain(ticks_fd)  # 'new package' ticks (raw bytes); take the newest package
                    got = read_package(self._meta, self._raw, decode)
                    if got is not None:
                        seq, sample, counters = got
                        self._counters(counters)
                        self._deliver(seq, sample)
                        if sample.received_s - last_alive > 0.02:
                            self._post(("alive",))
                            last_alive = sample.received_s
                elif not ready:
                    if not self._proc.is_alive():  # its last word may have come after the poll
                        raise HardwareFault(self._last_word() or "the link process died")
                    self._post(("alive",))
                if conn_fd in ready:
                    while self._conn.poll():
                        self._event(*self._conn.recv())
        except HardwareFault as exc:
            self._fail(str(exc))
        except (EOFError, OSError):
            if not self._stop.is_set():
                self._fail(self._last_word() or "the link process ended unexpectedly")
        except Exception as exc:  # the link must never die silently
            self._fail(f"driver link error: {type(exc).__name__}: {exc}")

    def _last_word(self) -> str:
        """The fault the link process reported before it ended, if any."""
        try:
            while self._conn.poll(0.2):
                kind, *rest = self._conn.recv()
                if kind == "fault":
                    return str(rest[0])
        except (EOFError, OSError):
            pass
        return ""

    def _event(self, kind: str, *rest: Any) -> None:
        if kind == "attached":
            self.command_sock = True
            self.attached.set()
        elif kind == "lost":
            self.command_sock = None
            self.on_fault(rest[0])  # the robot decides: expected after a protective stop
        elif kind == "fault":
            raise HardwareFault(rest[0])

    def _fail(self, text: str) -> None:
        self.fault = text
        self.alive = False
        self.on_fault(text)
