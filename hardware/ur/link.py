"""The driver's real-time link: one thread that receives every RTDE package at the controller
rate and answers each with one command frame on the reverse socket.

Per package the thread (1) decodes a :class:`Sample`, (2) updates the link health (packets,
gaps, controller-time jumps), (3) hands the sample to the robot's hook, which returns the
frame to send (a queued command, an urgent stop, or a keepalive), (4) sends it. More than
``max_missed`` missing periods (no package for ``(max_missed + 1)`` periods), a malformed
package or a closed socket end the link with a fault: a stop frame is sent if the command
channel still lives, then nothing more, so the control script's receive timeout brakes the
arm by itself.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hardware.errors import HardwareFault
from hardware.ur import frames as fr
from hardware.ur.rtde_client import RtdeClient, RtdeProtocolError, RtdeTimeout

#: what the driver reads from the controller every cycle
OUTPUTS = ["timestamp", "actual_q", "actual_qd", "actual_TCP_pose", "actual_TCP_speed", "actual_TCP_force",
           "target_q", "robot_mode", "safety_mode", "safety_status_bits", "runtime_state", "robot_status_bits",
           "output_int_register_24", "output_int_register_25", "output_int_register_26",
           "output_double_register_24"]
RAW_WRENCH = "ft_raw_wrench"


@dataclass(frozen=True)
class Sample:
    """One controller state (controller clock ``time_s``; ``received_s`` is the PC's
    monotonic clock). Poses and wrenches as UR vectors in base."""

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
    """Counters of the link (read by telemetry; written only by the link thread)."""

    packets: int = 0
    missed_periods: int = 0
    max_gap_s: float = 0.0
    frames_sent: int = 0
    ack_latency_s: float = math.nan
    recent_gaps_s: list[float] = field(default_factory=list)


def sample_from(values: dict[str, object], received_s: float) -> Sample:
    v = values
    raw = v.get(RAW_WRENCH)
    return Sample(
        float(v["timestamp"]), received_s, np.asarray(v["actual_q"], float), np.asarray(v["actual_qd"], float),
        np.asarray(v["target_q"], float), np.asarray(v["actual_TCP_pose"], float),
        np.asarray(v["actual_TCP_speed"], float), np.asarray(v["actual_TCP_force"], float),
        None if raw is None else np.asarray(raw, float), int(v["robot_mode"]), int(v["safety_mode"]),  # type: ignore[call-overload]
        int(v["safety_status_bits"]), int(v["runtime_state"]), int(v["robot_status_bits"]),  # type: ignore[call-overload]
        int(v["output_int_register_24"]), int(v["output_int_register_25"]),  # type: ignore[call-overload]
        int(v["output_int_register_26"]), float(v["output_double_register_24"]))  # type: ignore[arg-type]


class Link:
    """Owns the RTDE stream and the command socket. ``hook(sample) -> frame bytes | None``
    runs in the link thread for every package; ``on_fault(text)`` once when the link ends."""

    def __init__(self, rtde: RtdeClient, frequency_hz: float, max_missed: int,
                 hook: Callable[[Sample], bytes | None], on_fault: Callable[[str], None],
                 rt_priority: int = 0) -> None:
        self.rtde = rtde
        self.rt_priority = rt_priority
        self.scheduling = ""
        self.period_s = 1.0 / frequency_hz
        self.max_missed = max_missed
        self.hook, self.on_fault = hook, on_fault
        self.health = LinkHealth()
        self.command_sock: socket.socket | None = None
        self.stop_frame: Callable[[], bytes] | None = None
        self._sock_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ur-link", daemon=True)
        self.alive = False
        self.fault = ""

    def start(self) -> None:
        self.alive = True
        self._thread.start()

    def attach(self, sock: socket.socket | None) -> None:
        """Use ``sock`` as the command channel (None while the control script restarts)."""
        with self._sock_lock:
            old, self.command_sock = self.command_sock, sock
        if old is not None and old is not sock:
            _close(old)

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        self.attach(None)
        self.rtde.close()
        self.alive = False

    # ------------------------------------------------------------------ the thread
    def _run(self) -> None:
        from hardware.ur.realtime import make_current_thread_realtime

        self.scheduling = make_current_thread_realtime(self.rt_priority)
        stale_s = (self.max_missed + 1) * self.period_s
        last_t: float | None = None
        last_rx: float | None = None
        h = self.health
        try:
            while not self._stop.is_set():
                try:
                    values = self.rtde.receive(stale_s)
                except RtdeTimeout:
                    raise HardwareFault(
                        f"RTDE: no state from the controller for {stale_s * 1000:.0f} ms (more than "
                        f"{self.max_missed} missing periods of {self.period_s * 1000:.0f} ms)") from None
                now = time.monotonic()
                sample = sample_from(values, now)
                h.packets += 1
                if last_t is not None:
                    missed = round((sample.time_s - last_t) / self.period_s) - 1
                    if missed > 0:
                        h.missed_periods += missed
                    if missed > self.max_missed:
                        raise HardwareFault(f"RTDE: {missed} controller periods missing between packages "
                                            f"(controller time {last_t:.3f} -> {sample.time_s:.3f} s)")
                if last_rx is not None:
                    gap = now - last_rx
                    h.max_gap_s = max(h.max_gap_s, gap)
                    if len(h.recent_gaps_s) < 10000:
                        h.recent_gaps_s.append(gap)
                last_t, last_rx = sample.time_s, now
                frame = self.hook(sample)
                if frame is not None:
                    self._send(frame)
        except (HardwareFault, RtdeProtocolError) as exc:
            self._fail(str(exc))
        except Exception as exc:  # the link must never die silently
            self._fail(f"driver link error: {type(exc).__name__}: {exc}")

    def _send(self, frame: bytes) -> None:
        with self._sock_lock:
            sock = self.command_sock
            if sock is None:
                return
            try:
                sock.sendall(frame)
                self.health.frames_sent += 1
            except OSError as exc:
                self.command_sock = None
                _close(sock)
                raise HardwareFault(f"command channel to the control script lost ({exc}); "
                                    "the robot brakes by its receive timeout") from None

    def _fail(self, text: str) -> None:
        self.fault = text
        if self.stop_frame is not None:
            try:
                self._send(self.stop_frame())
            except HardwareFault:
                pass
        self.alive = False
        self.on_fault(text)


def _close(sock: socket.socket) -> None:
    try:
        sock.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass
    sock.close()


def stop_frame_bytes(timeout_ms: int, seq: int, decel_mps2: float, decel_radps2: float) -> bytes:
    """The urgent stop frame (a fixed form)."""
    return fr.encode(timeout_ms, seq, fr.Mode.STOP, [decel_mps2, decel_radps2])
