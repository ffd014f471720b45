"""The driver's real-time link, in its own process: it owns the RTDE stream and the command
socket, so the executive's work (perception, recording) never delays a keepalive.

The link process receives every RTDE package at the controller rate and answers each with one
command frame: the next frame the robot queued, else a keepalive. It forwards every package to
the driver process, where :class:`Link`'s thread decodes a :class:`Sample` and runs the robot's
per-package hook (status, force guard, limits), whose frames go back to the link process.
It ends with a fault (reported to the driver) when more than ``max_missed`` periods pass without
a package, a package is malformed, a socket closes, or the driver falls silent for
``DRIVER_SILENCE_S`` (it then stops sending, so the control script's receive timeout brakes the
arm). Before giving up it sends a stop frame if the command channel still lives.
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing as mp
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hardware.errors import HardwareFault
from hardware.ur import rtde_types as rt

#: what the driver reads from the controller every cycle
OUTPUTS = ["timestamp", "actual_q", "actual_qd", "actual_TCP_pose", "actual_TCP_speed", "actual_TCP_force",
           "target_q", "robot_mode", "safety_mode", "safety_status_bits", "runtime_state", "robot_status_bits",
           "output_int_register_24", "output_int_register_25", "output_int_register_26",
           "output_double_register_24"]
RAW_WRENCH = "ft_raw_wrench"
#: the link process stops keeping the arm alive when the driver process says nothing this long
DRIVER_SILENCE_S = 1.0


@dataclass(frozen=True)
class Sample:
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
META_SLOTS = 6  # seq, received_s, packets, missed periods, max gap s, frames sent
RAW_BYTES = 4096


def write_package(meta: Any, raw: Any, payload: bytes, received_s: float, counters: tuple[float, ...]) -> None:
    """Copy one package's packed values into shared memory under the seqlock (link process)."""
    meta[0] += 1.0  # odd: writing
    ctypes.memmove(raw, payload, len(payload))
    meta[1] = received_s
    meta[2:6] = counters
    meta[0] += 1.0  # even: done


def read_package(meta: Any, raw: Any, packer: Any, types: list[str], names: list[str]
                 ) -> tuple[float, dict[str, Any], float, tuple[float, ...]] | None:
    """A consistent copy of the newest package (driver process): (seq, values, received_s,
    counters), or None while it is being written."""
    for _ in range(10):
        seq = meta[0]
        if seq % 2:
            continue
        data = ctypes.string_at(raw, packer.size)
        info = meta[:]
        if meta[0] == seq:
            values = dict(zip(names, rt.unflatten(types, packer.unpack(data)), strict=True))
            return seq, values, info[1], tuple(info[2:6])
    return None


def sample_from(values: dict[str, Any], received_s: float) -> Sample:
    v = values
    raw = v.get(RAW_WRENCH)
    return Sample(
        float(v["timestamp"]), received_s, np.asarray(v["actual_q"], float), np.asarray(v["actual_qd"], float),
        np.asarray(v["target_q"], float), np.asarray(v["actual_TCP_pose"], float),
        np.asarray(v["actual_TCP_speed"], float), np.asarray(v["actual_TCP_force"], float),
        None if raw is None else np.asarray(raw, float), int(v["robot_mode"]), int(v["safety_mode"]),
        int(v["safety_status_bits"]), int(v["runtime_state"]), int(v["robot_status_bits"]),
        int(v["output_int_register_24"]), int(v["output_int_register_25"]),
        int(v["output_int_register_26"]), float(v["output_double_register_24"]))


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
        from hardware.ur.link_process import run_link

        self._proc = ctx.Process(target=run_link, args=(child, child_ticks, self._meta, self._raw, spec),
                                 name="ur-link", daemon=True)
        self._send_lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="ur-link-driver", daemon=True)
        self._stop = threading.Event()

    def start(self) -> None:
        """Start the link process and wait until its RTDE stream runs (bounded)."""
        self._proc.start()
        if not self._conn.poll(self.spec.timeout_s + 60.0):  # a spawned interpreter starts in ~1 s, slower when loaded
            self._proc.terminate()
            raise HardwareFault("the link process did not start")
        kind, *rest = self._conn.recv()
        if kind == "fault":
            self._proc.join(timeout=1.0)
            raise HardwareFault(rest[0])
        self.version, self.reverse_port, self.scheduling, self._types = rest[0], rest[1], rest[2], rest[3]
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
        h = self.health
        last_alive = 0.0
        last_seq = -1.0
        names = list(self.spec.outputs)
        packer = rt.struct_of(self._types)
        try:
            while not self._stop.is_set():
                if self._ticks.poll(0.1):
                    while self._ticks.poll():  # the link process says 'new package'; take the newest
                        self._ticks.recv_bytes()
                    got = read_package(self._meta, self._raw, packer, self._types, names)
                    if got is not None and got[0] != last_seq:
                        last_seq, values, received_s, counters = got
                        h.packets, h.missed_periods, h.max_gap_s, h.frames_sent = (
                            int(counters[0]), int(counters[1]), counters[2], int(counters[3]))
                        self.hook(sample_from(values, received_s))
                        if received_s - last_alive > 0.02:
                            self._post(("alive",))
                            last_alive = received_s
                elif not self._proc.is_alive():
                    raise HardwareFault("the link process died")
                else:
                    self._post(("alive",))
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
