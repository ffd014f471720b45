"""The URScript built-ins of the emulated controller, acting on the PyBullet cell.

Motions go to the cell's motion engine (the same trajectory code as the simulation): ``movej``
and ``movel`` block their thread until the motion ends; ``speedl`` and ``servoj`` block for
their ``t`` and keep the motion alive while re-issued; ``stopl``/``stopj`` brake. A motion
belongs to the thread that started it: when that thread ends or is killed and no other thread
commands a motion in the same cycle, the arm brakes. Force mode and freedrive are an
admittance on the measured wrench (velocity along the compliant axes); commands other than
``speedl`` are not combined with force mode in this emulator.
"""

from __future__ import annotations

import collections
import math
import socket
import threading
import time
from collections.abc import Generator
from typing import TYPE_CHECKING, Any

import numpy as np

from hardware.errors import LimitViolation
from hardware.interface import MotionStatus
from hardware.ur.emulator.interpreter import REQUIRED, Builtin, Pose, ScriptRuntimeError

if TYPE_CHECKING:
    from hardware.ur.emulator.controller import EmulatedController

R = REQUIRED
FORCE_GAIN_MPS_PER_N = 0.004
TORQUE_GAIN_RADPS_PER_NM = 0.05
FREEDRIVE_GAIN_MPS_PER_N = 0.01


class _Socket:
    """A client socket of the program. A background thread only connects; reads happen in the
    controller's own cycle (:meth:`take` drains the kernel's buffer without blocking), as on a
    controller whose interpreter services its sockets: a frame that arrived before the cycle
    started is seen in that cycle, whatever other threads of this process are doing."""

    def __init__(self) -> None:
        self.sock: socket.socket | None = None
        self.buf = bytearray()
        self.arrivals: collections.deque[tuple[float, bytes]] = collections.deque()
        self.lock = threading.Lock()
        self.closed = False
        self.connect_result: bool | None = None

    def connect(self, host: str, port: int, source: str) -> None:
        try:
            sock = socket.create_connection((host, port), timeout=2.0, source_address=(source, 0))
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setblocking(False)
        except OSError:
            self.connect_result = False
            self.closed = True
            return
        self.sock = sock
        self.connect_result = True

    def _pull(self) -> None:
        """Move what the kernel holds into ``arrivals`` (never blocks; caller holds the lock)."""
        while self.sock is not None and not self.closed:
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                data = b""
            if not data:
                self.closed = True
                return
            self.arrivals.append((time.monotonic(), data))

    def take(self, n: int, latency_s: float = 0.0) -> bytes | None:
        """``n`` bytes that arrived at least ``latency_s`` ago, or None."""
        with self.lock:
            self._pull()
            due = time.monotonic() - latency_s
            while self.arrivals and self.arrivals[0][0] <= due:
                self.buf += self.arrivals.popleft()[1]
            if len(self.buf) < n:
                return None
            out = bytes(self.buf[:n])
            del self.buf[:n]
            return out

    def close(self) -> None:
        self.closed = True
        if self.sock is not None:
            try:
                self.sock.close()
            except OSError:
                pass


def _vec(value: Any, n: int, what: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != n:
        raise ScriptRuntimeError(f"{what}: expected a list of {n} numbers, got {value!r}")
    arr = np.asarray([float(v) for v in value])
    if not np.all(np.isfinite(arr)):
        raise ScriptRuntimeError(f"{what}: numbers must be finite")
    return arr


class RobotBuiltins:
    """The built-in function table (``table``) bound to one controller."""

    def __init__(self, ctl: EmulatedController) -> None:
        self.ctl = ctl
        self.sockets: dict[str, _Socket] = {}
        self.motion_owner = 0  # thread id that owns the current motion
        self.motion_token = 0  # increments with every motion command
        self.orphaned = False
        self._commanded_this_cycle = False
        self.speed_until_s = -1.0
        self.speed_accel = 1.0
        self.force_mode: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self.freedrive = False
        self.speed_twist = np.zeros(6)
        self.latency_s = 0.0
        self.table: dict[str, Builtin] = {
            "movej": Builtin(self.movej, (("q", R), ("a", 1.4), ("v", 1.05), ("t", 0), ("r", 0)), True),
            "movel": Builtin(self.movel, (("pose", R), ("a", 1.2), ("v", 0.25), ("t", 0), ("r", 0)), True),
            "speedl": Builtin(self.speedl, (("xd", R), ("a", R), ("t", 0.0), ("aRot", None)), True),
            "servoj": Builtin(self.servoj, (("q", R), ("a", 0), ("v", 0), ("t", 0.002),
                                            ("lookahead_time", 0.1), ("gain", 300)), True),
            "stopl": Builtin(self.stopl, (("a", R), ("aRot", None)), True),
            "stopj": Builtin(self.stopj, (("a", R),), True),
            "sync": Builtin(self.sync, (), True),
            "sleep": Builtin(self.sleep, (("t", R),), True),
            "socket_open": Builtin(self.socket_open, (("address", R), ("port", R), ("socket_name", "socket_0")), True),
            "socket_read_binary_integer": Builtin(self.socket_read_binary_integer, (
                ("number", R), ("socket_name", "socket_0"), ("timeout", 2.0)), True),
            "socket_close": Builtin(self.socket_close, (("socket_name", "socket_0"),)),
            "textmsg": Builtin(self.textmsg, (("s1", R), ("s2", ""))),
            "write_output_integer_register": Builtin(self.write_int, (("address", R), ("value", R))),
            "write_output_float_register": Builtin(self.write_float, (("address", R), ("value", R))),
            "read_input_integer_register": Builtin(self.read_int, (("address", R),)),
            "get_steptime": Builtin(lambda: ctl.period_s, ()),
            "get_actual_joint_positions": Builtin(lambda: list(map(float, ctl.state().q_rad)), ()),
            "get_actual_tcp_pose": Builtin(self.get_actual_tcp_pose, ()),
            "get_tcp_force": Builtin(lambda: list(map(float, ctl.wrench_at_tcp())), ()),
            "norm": Builtin(self.norm, (("a", R),)),
            "force_mode": Builtin(self.force_mode_on, (("task_frame", R), ("selection_vector", R), ("wrench", R),
                                                       ("type", R), ("limits", R))),
            "end_force_mode": Builtin(self.force_mode_off, ()),
            "zero_ftsensor": Builtin(self.zero_ftsensor, ()),
            "freedrive_mode": Builtin(self.freedrive_on, ()),
            "end_freedrive_mode": Builtin(self.freedrive_off, ()),
            "set_tcp": Builtin(self.set_tcp, (("pose", R),)),
            "set_payload": Builtin(self.set_payload, (("m", R), ("cog", None))),
        }

    # ------------------------------------------------------------------ lifecycle hooks
    def program_started(self) -> None:
        self.motion_owner, self.orphaned = 0, False

    def program_ended(self) -> None:
        for s in self.sockets.values():
            s.close()
        self.sockets.clear()
        self.force_mode, self.freedrive = None, False
        if self.ctl.engine.status is MotionStatus.MOVING:
            self.ctl.engine.stop(None)

    def thread_ended(self, tid: int) -> None:
        if tid == self.motion_owner and self.ctl.engine.status is MotionStatus.MOVING:
            self.orphaned = True

    def end_of_cycle(self) -> None:
        """Brake orphaned or expired motions, run force mode / freedrive."""
        eng, now = self.ctl.engine, self.ctl.time_s
        if self.orphaned and not self._commanded_this_cycle and eng.status is MotionStatus.MOVING:
            eng.stop(None)
        self._commanded_this_cycle = False
        self.orphaned = False
        if self.speed_until_s >= 0 and now > self.speed_until_s + self.ctl.period_s:
            self.speed_until_s = -1.0
            if eng.status is MotionStatus.MOVING:
                eng.stop(self.speed_accel)
        if (self.force_mode is not None or self.freedrive) and not eng.protective_stop_latched:
            self._admittance()

    def close(self) -> None:
        self.program_ended()

    # ------------------------------------------------------------------ motion helpers
    def _claim(self) -> int:
        self.motion_token += 1
        self.motion_owner = self.ctl.interp.current_tid if self.ctl.interp else 0
        self._commanded_this_cycle = True
        self.speed_until_s = -1.0
        return self.motion_token

    def _wait(self, token: int) -> Generator[None, None, None]:
        while token == self.motion_token and self.ctl.engine.status is MotionStatus.MOVING:
            yield

    def _engine_call(self, what: str, fn: Any, *args: Any) -> None:
        try:
            fn(*args)
        except LimitViolation as exc:
            raise ScriptRuntimeError(f"{what}: {exc}") from None

    def _cell_target(self, pose: Any) -> np.ndarray:
        from hardware.ur.emulator.controller import pose_matrix

        user = pose_matrix(_vec(pose, 6, "pose"))
        return user @ np.linalg.inv(self.ctl.tcp2flange) @ self.ctl.cell.kinematics.tcp2flange

    def _joints(self, value: Any, what: str) -> np.ndarray:
        if isinstance(value, Pose):
            target = self._cell_target(value)
            try:
                return self.ctl.cell.kinematics.ik(target, self.ctl.engine.q_cmd).q_rad
            except LimitViolation as exc:
                raise ScriptRuntimeError(f"{what}: {exc}") from None
        return _vec(value, 6, what)

    # ------------------------------------------------------------------ motions
    def movej(self, q: Any, a: float, v: float, t: float, r: float) -> Generator[None, None, None]:
        target = self._joints(q, "movej")
        token = self._claim()
        self._engine_call("movej", self.ctl.engine.move_joints, target, float(v), float(a))
        yield from self._wait(token)

    def movel(self, pose: Any, a: float, v: float, t: float, r: float) -> Generator[None, None, None]:
        if isinstance(pose, Pose):
            target = self._cell_target(pose)
        else:
            target = self.ctl.cell.kinematics.tcp2base(_vec(pose, 6, "movel"))
        token = self._claim()
        self._engine_call("movel", self.ctl.engine.move_linear, target, float(v), float(a))
        yield from self._wait(token)

    def speedl(self, xd: Any, a: float, t: float, a_rot: Any) -> Generator[None, None, None]:
        twist = _vec(xd, 6, "speedl")
        eng = self.ctl.engine
        # the commanded twist is at the configured TCP; the cell's TCP moves with w x r more
        tcp = self.ctl.tcp_pose()
        cell = self.ctl.state().tcp2base
        twist_cell = twist.copy()
        twist_cell[:3] += np.cross(twist[3:], cell[:3, 3] - tcp[:3, 3])
        same = (self.motion_owner == (self.ctl.interp.current_tid if self.ctl.interp else 0)
                and np.array_equal(twist, self.speed_twist) and eng.status is MotionStatus.MOVING
                and self.speed_until_s >= 0)
        if not same:
            token = self._claim()
            if self.force_mode is None:
                self._engine_call("speedl", eng.move_velocity, twist_cell, float(a))
        else:
            token = self.motion_token
            self._commanded_this_cycle = True
        self.speed_twist, self.speed_accel = twist, float(a)
        cycles = max(1, math.ceil(float(t) / self.ctl.period_s - 1e-9))
        self.speed_until_s = self.ctl.time_s + cycles * self.ctl.period_s
        for _ in range(cycles):
            if token != self.motion_token:
                return
            yield

    def servoj(self, q: Any, a: float, v: float, t: float, lookahead_time: float,
               gain: float) -> Generator[None, None, None]:
        target = _vec(q, 6, "servoj")
        eng = self.ctl.engine
        prev = eng.q_cmd.copy()
        alpha = min(1.0, float(t) / max(float(lookahead_time), 1e-3))
        step = np.clip((target - prev) * alpha, -self.ctl.limits.max_joint_speed_radps * t,
                       self.ctl.limits.max_joint_speed_radps * t)
        token = self._claim()
        self._engine_call("servoj", eng.servo, prev + step)
        for _ in range(max(1, math.ceil(float(t) / self.ctl.period_s - 1e-9))):
            if token != self.motion_token:
                return
            yield

    def stopl(self, a: float, a_rot: Any = None) -> Generator[None, None, None]:
        token = self._claim()
        self._engine_call("stopl", self.ctl.engine.stop, float(a))
        yield from self._wait(token)

    def stopj(self, a: float) -> Generator[None, None, None]:
        token = self._claim()
        self._engine_call("stopj", self.ctl.engine.stop, None)
        yield from self._wait(token)

    def sync(self) -> Generator[None, None, None]:
        yield

    def sleep(self, t: float) -> Generator[None, None, None]:
        for _ in range(max(1, math.ceil(float(t) / self.ctl.period_s - 1e-9))):
            yield

    # ------------------------------------------------------------------ sockets
    def socket_open(self, address: str, port: int, name: str) -> Generator[None, None, bool]:
        old = self.sockets.pop(str(name), None)
        if old is not None:
            old.close()
        sock = _Socket()
        self.sockets[str(name)] = sock
        threading.Thread(target=sock.connect, args=(str(address), int(port), self.ctl.host), daemon=True,
                         name=f"urscript-socket-{name}").start()
        while sock.connect_result is None:
            yield
        return bool(sock.connect_result)

    def socket_read_binary_integer(self, number: int, name: str, timeout: float) -> Generator[None, None, list[int]]:
        sock = self.sockets.get(str(name))
        n = int(number)
        if sock is None or not 1 <= n <= 30:
            raise ScriptRuntimeError(f"socket_read_binary_integer: no socket '{name}' or bad count {number}")
        # the timeout runs on the wall clock, as on a controller (whose cycles are wall-clock periods);
        # when this emulator catches up after a late cycle its cycles run faster than that
        started = time.monotonic()
        while True:
            data = sock.take(4 * n, self.latency_s)
            if data is not None:
                return [n, *(int.from_bytes(data[i:i + 4], "big", signed=True) for i in range(0, 4 * n, 4))]
            if (sock.closed and not sock.arrivals) or (timeout > 0 and time.monotonic() - started >= timeout):
                return [0]
            yield

    def socket_close(self, name: str) -> None:
        sock = self.sockets.pop(str(name), None)
        if sock is not None:
            sock.close()

    # ------------------------------------------------------------------ the rest
    def textmsg(self, s1: Any, s2: Any) -> None:
        self.ctl.log(f"{_text(s1)}{_text(s2)}", level=3, source="Program")

    def write_int(self, address: int, value: Any) -> None:
        if not 0 <= int(address) < 48:
            raise ScriptRuntimeError(f"write_output_integer_register: address {address} not in 0-47")
        v = int(value)
        if not -(2**31) <= v < 2**31:
            raise ScriptRuntimeError("write_output_integer_register: value out of int32 range")
        self.ctl.int_registers[int(address)] = v

    def write_float(self, address: int, value: Any) -> None:
        if not 0 <= int(address) < 48:
            raise ScriptRuntimeError(f"write_output_float_register: address {address} not in 0-47")
        self.ctl.double_registers[int(address)] = float(value)

    def read_int(self, address: int) -> int:
        return int(self.ctl.input_values.get(f"input_int_register_{int(address)}", 0))

    def get_actual_tcp_pose(self) -> Pose:
        from hardware.ur.emulator.controller import pose_vector

        return Pose(pose_vector(self.ctl.tcp_pose()))

    @staticmethod
    def norm(a: Any) -> float:
        if isinstance(a, list):
            return float(np.linalg.norm(_vec(a, len(a), "norm")))
        return abs(float(a))

    def force_mode_on(self, task_frame: Any, selection: Any, wrench: Any, kind: Any, limits: Any) -> None:
        from hardware.ur.emulator.controller import pose_matrix

        frame = pose_matrix(_vec(task_frame, 6, "force_mode task_frame"))
        sel = _vec(selection, 6, "force_mode selection_vector") > 0.5
        self.force_mode = (frame, sel, _vec(wrench, 6, "force_mode wrench"), _vec(limits, 6, "force_mode limits"))
        if int(kind) not in (1, 2, 3):
            raise ScriptRuntimeError(f"force_mode: type must be 1, 2 or 3, got {kind}")

    def force_mode_off(self) -> None:
        if self.force_mode is not None and self.ctl.engine.status is MotionStatus.MOVING:
            self.ctl.engine.stop(None)
        self.force_mode = None

    def zero_ftsensor(self) -> None:
        self.ctl.ft_zero = self.ctl.wrench_at_tcp(zeroed=False)

    def freedrive_on(self) -> None:
        self.freedrive = True

    def freedrive_off(self) -> None:
        self.freedrive = False
        if self.ctl.engine.status is MotionStatus.MOVING:
            self.ctl.engine.stop(None)

    def set_tcp(self, pose: Any) -> None:
        from hardware.ur.emulator.controller import pose_matrix

        self.ctl.tcp2flange = pose_matrix(_vec(pose, 6, "set_tcp"))

    def set_payload(self, m: Any, cog: Any) -> None:
        mass = float(m)
        if not 0.0 <= mass <= 35.0:
            raise ScriptRuntimeError(f"set_payload: mass {mass} kg out of range")
        self.ctl.payload_kg = mass
        if cog is not None:
            self.ctl.payload_cog_m = list(map(float, _vec(cog, 3, "set_payload cog")))

    def _admittance(self) -> None:
        """Velocity along the compliant axes from the wrench error (force mode) or along the
        measured wrench (freedrive)."""
        w = self.ctl.wrench_at_tcp()
        eng = self.ctl.engine
        if self.freedrive:
            twist = np.concatenate([w[:3] * FREEDRIVE_GAIN_MPS_PER_N, w[3:] * TORQUE_GAIN_RADPS_PER_NM])
            twist = np.where(np.abs(w) > np.array([3.0] * 3 + [0.3] * 3), twist, 0.0)
        else:
            assert self.force_mode is not None
            frame, sel, target, lim = self.force_mode
            rot = frame[:3, :3]
            w_task = np.concatenate([rot.T @ w[:3], rot.T @ w[3:]])
            v_task = np.concatenate([(target[:3] + w_task[:3]) * FORCE_GAIN_MPS_PER_N,
                                     (target[3:] + w_task[3:]) * TORQUE_GAIN_RADPS_PER_NM])
            v_task = np.clip(v_task, -lim, lim)
            base_cmd = self.speed_twist if self.speed_until_s >= 0 else np.zeros(6)
            cmd_task = np.concatenate([rot.T @ base_cmd[:3], rot.T @ base_cmd[3:]])
            v_task = np.where(sel, v_task, cmd_task)
            twist = np.concatenate([rot @ v_task[:3], rot @ v_task[3:]])
        try:
            eng.move_velocity(twist, 2.0)
        except LimitViolation:
            eng.stop(None)


def _text(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, Pose):
        return "p[" + ", ".join(f"{v:g}" for v in value) + "]"
    if isinstance(value, bool):
        return "True" if value else "False"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)
