"""The emulated UR controller: robot and safety state, programs, registers and the motion of
the PyBullet charging cell, advanced one controller cycle (2 ms, 500 Hz) at a time.

:meth:`EmulatedController.cycle` (called by the emulator's real-time loop, never blocking on
the network) runs the program's threads, steps the cell and publishes a :class:`Snapshot`.
Network servers only call the thread-safe methods (``submit_program``, ``dashboard_*``,
``snapshot``, ``messages``). Poses on the wire are UR vectors ``[x, y, z, rx, ry, rz]``
(metres, rotation vector) of the configured TCP in ``base``; ``actual_TCP_force`` is the
wrench the environment exerts on the tool, at the TCP, in base orientation, minus the zero
set by ``zero_ftsensor()``.
"""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from hardware.interface import RobotState, SafetyLimits
from hardware.sim import CellConfig, ChargingCell
from hardware.transforms import FloatArray
from hardware.ur import rtde_types as rt
from hardware.ur.emulator.builtins import RobotBuiltins
from hardware.ur.emulator.interpreter import Interpreter
from hardware.ur.emulator.urscript import ScriptCompileError, compile_program

POLYSCOPE_VERSION = (5, 11, 0, 108249)  # e-Series, 500 Hz
CB3_VERSION = (3, 15, 7, 106331)  # CB3, 125 Hz
PROTECTIVE_UNLOCK_WAIT_S = 5.0


def pose_vector(pose: FloatArray) -> list[float]:
    """A 4x4 pose as UR's ``[x, y, z, rx, ry, rz]``."""
    return [*map(float, pose[:3, 3]), *map(float, pin.log3(np.ascontiguousarray(pose[:3, :3])))]


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """a x b for 3-vectors (numpy's cross is ~50x slower for one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def pose_matrix(vec: Any) -> FloatArray:
    """UR's ``[x, y, z, rx, ry, rz]`` as a 4x4 pose."""
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(np.asarray(vec[3:6], float)).as_matrix()
    out[:3, 3] = np.asarray(vec[:3], float)
    return out


@dataclass
class Snapshot:
    """The controller's state after one cycle (values by RTDE output name, see ``get``)."""

    values: dict[str, Any]
    cycle: int
    time_s: float
    int_registers: tuple[int, ...] = ()
    double_registers: tuple[float, ...] = ()

    def get(self, name: str, rtde_type: str) -> Any:
        """The value of an output, or the zero of its type if this emulator has none."""
        v = self.values.get(name)
        if v is not None:
            return v
        if name.startswith("output_int_register_"):
            return self.int_registers[int(name.rsplit("_", 1)[1])]
        if name.startswith("output_double_register_"):
            return self.double_registers[int(name.rsplit("_", 1)[1])]
        return _ZEROS[rtde_type]


_ZEROS: dict[str, Any] = {"BOOL": False, "UINT8": 0, "UINT32": 0, "UINT64": 0, "INT32": 0, "DOUBLE": 0.0,
                          "VECTOR3D": (0.0,) * 3, "VECTOR6D": (0.0,) * 6, "VECTOR6INT32": (0,) * 6,
                          "VECTOR6UINT32": (0,) * 6}


@dataclass
class Message:
    """A controller log line (textmsg, compile/runtime errors, program start/stop)."""

    text: str
    level: int = 1  # 0 exception, 1 error... RTDE: 0 EXCEPTION, 1 ERROR, 2 WARNING, 3 INFO
    source: str = "Controller"
    time_s: float = 0.0


@dataclass
class ControllerSettings:
    """How the emulated controller starts and behaves."""

    frequency_hz: float = 500.0
    start_state: str = "running"  # power_off | idle | running
    remote_control: bool = True
    force_limit_n: float = 200.0  # the controller's own protective-stop force
    seed: int = 0
    cell: CellConfig = field(default_factory=lambda: CellConfig.model_validate({}))


class EmulatedController:
    """The controller. ``cycle()`` is called once per period by one thread (the real-time
    loop); everything else may be called from server threads."""

    def __init__(self, settings: ControllerSettings | None = None) -> None:
        self.settings = s = settings or ControllerSettings()
        self.period_s = 1.0 / s.frequency_hz
        self.limits = SafetyLimits(max_tcp_speed_mps=1.0, max_tcp_accel_mps2=5.0,
                                   max_tcp_angular_speed_radps=3.0, max_joint_speed_radps=3.15,
                                   max_force_n=s.force_limit_n, max_torque_nm=40.0,
                                   workspace_min_m=(-2.0, -2.0, -1.0), workspace_max_m=(2.0, 2.0, 2.0))
        self.cell = ChargingCell(s.cell, seed=s.seed, limits=self.limits)
        self.robot = self.cell.robot
        self.engine = self.robot.engine
        # A controller plans a move in well under a cycle; the engine's up-front path checks (up
        # to 60 IK solves) would stall this real-time loop for tens of ms. The driver ran them
        # before sending; an IK failure on the way is still a protective stop (engine.advance).
        self.engine.check_paths = False
        self.lock = threading.RLock()
        self.host = "127.0.0.1"  # the controller's own address (its script sockets connect from it)
        self.powered = s.start_state in ("idle", "running")
        self.brakes_released = s.start_state == "running"
        self.remote_control = s.remote_control
        self.safety_mode = rt.SAFETY_NORMAL
        self.protective_since_s: float | None = None
        self.estop = False
        self.popup_open = False
        self.cycle_count = 0
        self.time_s = 0.0
        self.program_name = ""
        self.interp: Interpreter | None = None
        self.int_registers = [0] * 48
        self.double_registers = [0.0] * 48
        self.input_values: dict[str, Any] = {}
        self.tcp2flange = self.cell.kinematics.tcp2flange.copy()
        self.payload_kg, self.payload_cog_m = 0.0, [0.0, 0.0, 0.0]
        self.ft_zero = np.zeros(6)
        self._wrench_now = np.zeros(6)
        self._wrench_cycle = -1
        self._state_cycle = -1
        self._cell_flange2tcp = np.linalg.inv(self.cell.kinematics.tcp2flange)
        self._state = self.robot.state()
        self.builtins = RobotBuiltins(self)
        self._pending_programs: collections.deque[tuple[Interpreter, str]] = collections.deque()
        compile_program("sync()\n", frozenset(self.builtins.table))  # builds the parser once
        self._messages: collections.deque[Message] = collections.deque(maxlen=500)
        self._message_seq = 0
        self._cmd_prev = self.engine.q_cmd.copy()
        self.snapshot_ = self._make_snapshot()

    # ------------------------------------------------------------------ thread-safe API
    def submit_program(self, text: str, source: str = "30002") -> None:
        """Compile a URScript program (from 30001/30002/30003) in the caller's thread and queue
        it to start at the next cycle; a compile error is logged and nothing starts."""
        try:
            program = compile_program(text, frozenset(self.builtins.table))
            interp = Interpreter(program, self.builtins.table, self.builtins.thread_ended)
        except ScriptCompileError as exc:
            self.log(f"{exc} (program not started)", level=1, source="Compiler")
            return
        self._pending_programs.append((interp, source))

    def snapshot(self) -> Snapshot:
        return self.snapshot_

    def log(self, text: str, level: int = 3, source: str = "Controller") -> None:
        with self.lock:
            self._messages.append(Message(text, level, source, self.time_s))
            self._message_seq += 1

    def messages_since(self, seq: int) -> tuple[int, list[Message]]:
        """Messages logged after sequence number ``seq``; returns the new sequence number."""
        with self.lock:
            n = self._message_seq - seq
            items = list(self._messages)[-n:] if n > 0 else []
            return self._message_seq, items

    @property
    def version(self) -> tuple[int, int, int, int]:
        """The software version this controller reports (CB3 at 125 Hz, else e-Series)."""
        return CB3_VERSION if self.settings.frequency_hz <= 125 else POLYSCOPE_VERSION

    @property
    def program_running(self) -> bool:
        return self.interp is not None and not self.interp.finished

    @property
    def robot_mode(self) -> int:
        if not self.powered:
            return 3
        return 7 if self.brakes_released else 5

    # ------------------------------------------------------------------ dashboard actions
    def power_on(self) -> None:
        with self.lock:
            if not self.estop:
                self.powered = True

    def power_off(self) -> None:
        with self.lock:
            self.stop_program("powered off")
            self.powered = False
            self.brakes_released = False

    def brake_release(self) -> None:
        with self.lock:
            if self.powered and not self.estop:
                self.brakes_released = True
                self.engine.hold_at(self.robot.state().q_rad)

    def unlock_protective_stop(self) -> str | None:
        """Clear a protective stop; returns why not (the 5 s rule), else None."""
        with self.lock:
            if self.safety_mode != rt.SAFETY_PROTECTIVE_STOP:
                return None
            since = self.protective_since_s or 0.0
            if self.time_s - since < PROTECTIVE_UNLOCK_WAIT_S:
                return ("Cannot unlock protective stop until 5s after occurrence. Always inspect cause of "
                        "protective stop before unlocking")
            self.safety_mode = rt.SAFETY_NORMAL
            self.protective_since_s = None
            self.engine.reset_protective_stop()
            self.engine.hold_at(self.robot.state().q_rad)
            self.log("protective stop unlocked")
            return None

    def protective_stop(self, reason: str) -> None:
        """Enter a protective stop: the program stops, the arm holds where it is."""
        with self.lock:
            if self.safety_mode == rt.SAFETY_PROTECTIVE_STOP or self.estop:
                return
            self.safety_mode = rt.SAFETY_PROTECTIVE_STOP
            self.protective_since_s = self.time_s
            self.popup_open = True
            if not self.engine.protective_stop_latched:
                self.engine.protective_stop(reason)
                self.engine.hold_at(self.robot.state().q_rad)
            self.stop_program(f"protective stop: {reason}")
            self.log(f"C204A0: protective stop: {reason}", level=1, source="Safety")

    def emergency_stop(self, pressed: bool = True) -> None:
        """Press (or release) the emergency stop: the arm stops and powers off (brakes engage)."""
        with self.lock:
            if pressed:
                self.estop = True
                self.safety_mode = 7
                if not self.engine.protective_stop_latched:
                    self.engine.protective_stop("emergency stop")
                    self.engine.hold_at(self.robot.state().q_rad)
                self.stop_program("emergency stop")
                self.powered = False
                self.brakes_released = False
                self.log("emergency stop pressed", level=1, source="Safety")
            else:
                self.estop = False
                self.safety_mode = rt.SAFETY_NORMAL
                self.engine.reset_protective_stop()
                self.log("emergency stop released")

    def stop_program(self, why: str = "stopped") -> None:
        with self.lock:
            if self.interp is not None and not self.interp.finished:
                self.interp.stop()
                self.log(f"PROGRAM_{self.program_name}_STOPPED ({why})", level=3, source="Program")
            self.builtins.program_ended()

    # ------------------------------------------------------------------ the cycle
    def cycle(self) -> None:
        """One controller period: programs, threads, physics, snapshot. Blocks ~0.3 ms."""
        with self.lock:
            while self._pending_programs:
                self._start_program(*self._pending_programs.popleft())
            ready = self.robot_mode == 7 and self.safety_mode == rt.SAFETY_NORMAL
            if self.interp is not None and not self.interp.finished:
                if ready:
                    self.interp.cycle()
                    if self.interp.finished:
                        self._program_ended()
                else:
                    self.stop_program("robot not running")
            self.builtins.end_of_cycle()
            self.cell.step(self.period_s)
            if self.engine.protective_stop_latched and self.safety_mode == rt.SAFETY_NORMAL and not self.estop:
                self.protective_stop(self.engine.stop_reason or "force limit")
            self.cycle_count += 1
            self.time_s = self.cycle_count * self.period_s
            self.snapshot_ = self._make_snapshot()

    def _start_program(self, interp: Interpreter, source: str) -> None:
        program = interp.program
        why = self._not_ready()
        if why:
            self.log(f"cannot start program '{program.name}': {why}", level=1, source="Program")
            return
        self.stop_program("preempted by a new program")
        self.interp, self.program_name = interp, program.name
        self.builtins.program_started()
        self.log(f"PROGRAM_{program.name}_STARTED (from port {source})", source="Program")

    def _not_ready(self) -> str:
        if self.estop:
            return "emergency stop"
        if not self.remote_control:
            return "the robot is in local control"
        if self.safety_mode != rt.SAFETY_NORMAL:
            return rt.SAFETY_MODE_NAMES.get(self.safety_mode, str(self.safety_mode))
        if self.robot_mode != 7:
            return f"robot mode {rt.ROBOT_MODE_NAMES[self.robot_mode]}"
        return ""

    def _program_ended(self) -> None:
        assert self.interp is not None
        if self.interp.error is not None:
            self.log(f"{self.interp.error} in program '{self.program_name}'", level=1, source="Runtime")
        self.log(f"PROGRAM_{self.program_name}_STOPPED", source="Program")
        self.builtins.program_ended()

    # ------------------------------------------------------------------ state
    def tcp_pose(self, q: FloatArray | None = None) -> FloatArray:
        """The configured TCP in base (4, 4) at joints ``q`` (default: measured)."""
        qv = self.state().q_rad if q is None else q
        return self.cell.kinematics.flange2base(qv) @ self.tcp2flange

    def wrench_at_tcp(self, zeroed: bool = True) -> FloatArray:
        """Environment-on-tool wrench at the configured TCP, base orientation (6,)."""
        w = self._wrench_now if self._wrench_cycle == self.cycle_count else self._compute_wrench()
        return w - self.ft_zero if zeroed else w.copy()

    def state(self) -> RobotState:
        """The cell robot's state after the last cycle (the cell never tares: raw wrench)."""
        if self._state_cycle != self.cycle_count:
            self._state = self.robot.state()
            self._state_cycle = self.cycle_count
        return self._state

    def _compute_wrench(self) -> FloatArray:
        st = self.state()
        cell_tcp = st.tcp2base
        flange = cell_tcp @ self._cell_flange2tcp
        raw = st.wrench_tcp  # the cell's reading in its TCP frame
        rot = cell_tcp[:3, :3]
        f, m = rot @ raw[:3], rot @ raw[3:]
        r = cell_tcp[:3, 3] - (flange @ self.tcp2flange)[:3, 3]
        self._wrench_now = np.concatenate([f, m + cross(r, f)])
        self._wrench_cycle = self.cycle_count
        return self._wrench_now

    def _make_snapshot(self) -> Snapshot:
        st = self.state()
        q, qd = st.q_rad, st.qd_radps
        tcp = self.tcp_pose(q)
        twist = st.tcp_twist_base.copy()
        twist[:3] += cross(twist[3:], tcp[:3, 3] - st.tcp2base[:3, 3])
        q_cmd = self.engine.q_cmd.copy()
        qd_cmd = (q_cmd - self._cmd_prev) / self.period_s
        self._cmd_prev = q_cmd
        target_tcp = self.cell.kinematics.flange2base(q_cmd) @ self.tcp2flange
        raw_wrench = self._compute_wrench()
        wrench = raw_wrench - self.ft_zero
        running = self.program_running
        safety_bits = 1 << rt.SAFETY_BIT_NORMAL if self.safety_mode == rt.SAFETY_NORMAL else 0
        if self.safety_mode == rt.SAFETY_PROTECTIVE_STOP:
            safety_bits |= 1 << rt.SAFETY_BIT_PROTECTIVE_STOP | 1 << rt.SAFETY_BIT_STOPPED_DUE_TO_SAFETY
        if self.estop:
            safety_bits |= (1 << rt.SAFETY_BIT_ROBOT_ESTOP | 1 << rt.SAFETY_BIT_EMERGENCY_STOPPED
                            | 1 << rt.SAFETY_BIT_STOPPED_DUE_TO_SAFETY)
        values: dict[str, Any] = {
            "timestamp": self.time_s, "actual_q": tuple(q), "actual_qd": tuple(qd),
            "target_q": tuple(q_cmd), "target_qd": tuple(qd_cmd),
            "actual_TCP_pose": tuple(pose_vector(tcp)), "actual_TCP_speed": tuple(twist),
            "actual_TCP_force": tuple(wrench), "target_TCP_pose": tuple(pose_vector(target_tcp)),
            "ft_raw_wrench": tuple(raw_wrench),
            "robot_mode": self.robot_mode, "safety_mode": self.safety_mode,
            "safety_status": self.safety_mode, "safety_status_bits": safety_bits,
            "runtime_state": rt.RUNTIME_PLAYING if running else 1,
            "robot_status_bits": (1 if self.powered else 0) | (2 if running else 0),
            "joint_mode": (253,) * 6 if self.robot_mode == 7 else (255,) * 6,
            "speed_scaling": 1.0, "target_speed_fraction": 1.0,
            "tcp_force_scalar": float(np.linalg.norm(wrench[:3])),
            "payload": self.payload_kg, "payload_cog": tuple(self.payload_cog_m),
            "actual_main_voltage": 48.0, "actual_robot_voltage": 48.0 if self.powered else 0.0,
            "joint_temperatures": (30.0,) * 6, "actual_execution_time": 0.3,
        }
        if self.input_values:
            values.update(self.input_values)
        return Snapshot(values, self.cycle_count, self.time_s, tuple(self.int_registers),
                        tuple(self.double_registers))

    def close(self) -> None:
        with self.lock:
            self.stop_program("emulator closing")
            self.builtins.close()
            self.cell.close()

