"""The ``Robot`` of a real UR controller (CB3 3.14+ at 125 Hz, e-Series 5.9+ at 500 Hz).

Every command is validated against the :class:`SafetyLimits` with the shared motion checks
(``MotionEngine``: workspace, speeds, joint rates, a continuous IK path) before anything is
sent, then becomes one frame of a fixed form (:mod:`hardware.ur.frames`) queued for the link
thread, which sends one frame per controller cycle: a command reaches the control script
within two control periods. Per RTDE package (link thread, controller rate) the robot also
checks the force limits, the force guard (the script checks it too, every cycle) and the
workspace of velocity motions, and follows the script's registers (24 ack, 25 done, 26 how).

Protective stops: the driver's own (a limit) clear at ``reset_protective_stop()``; the
controller's need 5 s, an unlock and a restart of the control script: ``reset_protective_stop()``
starts that recovery in a thread (logged step by step), and a motion commanded meanwhile is
held (reported MOVING) until the arm accepts commands again. An emergency stop, a lost link
or a stopped control script is a fault (``state().fault``).
"""

from __future__ import annotations

import collections
import math
import threading
import time
from typing import Any

import numpy as np

from hardware import limits as lim
from hardware.errors import HardwareFault, LimitViolation
from hardware.interface import CameraFrame, CameraIntrinsics, MotionStatus, Robot, RobotState, SafetyLimits, StopCause
from hardware.kinematics import ROBOT_MODELS, Ur5Kinematics
from hardware.motion import MotionEngine
from hardware.transforms import FloatArray
from hardware.ur import frames as fr
from hardware.ur import rtde_types as rt
from hardware.ur.config import UrConfig
from hardware.ur.link import HEARTBEAT_S, MOTION_TICK_S, Sample
from hardware.ur.poses import pose_matrix, pose_vector
from hardware.ur.session import Session

_MOTION = {fr.Mode.MOVEJ, fr.Mode.MOVEL, fr.Mode.SPEEDL, fr.Mode.SERVOJ, fr.Mode.STOP}
_ESTOP_BITS = ((1 << rt.SAFETY_BIT_ROBOT_ESTOP) | (1 << rt.SAFETY_BIT_EMERGENCY_STOPPED)
               | (1 << rt.SAFETY_BIT_SYSTEM_ESTOP))
_GUARD_BACKUP_PACKETS = 3


def _to_tcp(wrench_base: FloatArray, tcp2base: FloatArray) -> FloatArray:
    """A wrench (6,: N, N m) given in base axes, in the TCP's axes (same reference point): the
    force and the moment rows times the TCP's rotation in one product (per package: no temporaries)."""
    return (np.asarray(wrench_base, float).reshape(2, 3) @ tcp2base[:3, :3]).reshape(6)


def _norm3(v: Any) -> float:
    """|v| of a 3-vector as a float (cheaper than numpy's norm at the controller rate)."""
    x, y, z = np.asarray(v, dtype=float)[:3].tolist()
    return math.sqrt(x * x + y * y + z * z)


class UrRobot(Robot):
    """A UR arm over RTDE + the control script. ``connect()`` blocks (bounded by timeouts)."""

    def __init__(self, config: UrConfig, limits: SafetyLimits, camera: Any = None, ft_sensor: Any = None) -> None:
        self.config = config
        self._limits = limits
        self.kinematics = Ur5Kinematics(config.tcp2flange, robot_model=config.robot_model)
        self.camera = camera
        self.ft_sensor = ft_sensor
        self.session = Session(config, self._on_sample, self._on_link_fault, limits.max_tcp_accel_mps2)
        self.events: collections.deque[tuple[str, str]] = collections.deque(maxlen=500)
        self._lock = threading.RLock()
        self._last: Sample | None = None
        self._status = MotionStatus.IDLE
        self._cause: StopCause | None = None
        self._reason = ""
        self._seq = 0
        self._queue: collections.deque[tuple[int, bytes, bool]] = collections.deque()  # frames made offline
        self._motion_seq = 0
        self._motion_kind = fr.Mode.IDLE
        self._pending_cause: tuple[StopCause, str] | None = None
        self._guard_n: float | None = None
        self._guard_count = 0
        self._joint_accel = 1.0
        self._latched = ""  # the driver's own protective stop
        self._controller_ps = False
        self._ps_since_s = 0.0
        self._reset_requested = False
        self._deferred: tuple[fr.Mode, list[float], float | None, float] | None = None
        self._recovery: threading.Thread | None = None
        self._fault: str | None = None
        self._sent_at: dict[int, float] = {}
        self._zero_seq = 0
        self._interim_offset: np.ndarray | None = None
        self._pc_offset = np.zeros(6)
        self._watch_offset: np.ndarray | None = None
        self._watch_guard: float | None = None
        self._watch_levels = (0.0, 0.0)
        self.ack_latencies_s: collections.deque[float] = collections.deque(maxlen=2000)

    # ------------------------------------------------------------------ lifecycle
    def connect(self) -> None:
        """Check the controller, start RTDE, send the control script, wait for it to connect
        back, set TCP and payload, check the kinematic model. Raises HardwareFault or
        ConfigError (nothing moves)."""
        if self.ft_sensor is not None:
            self.ft_sensor.start()
        self.session.connect(self.kinematics)
        try:
            c = self.config
            self._enqueue(fr.Mode.SET_TCP, pose_vector(c.tcp2flange), motion=False)
            seq = self._enqueue(fr.Mode.SET_PAYLOAD, [c.payload_kg, *c.payload_cog_m], motion=False)
            self._wait_ack(seq, c.connect_timeout_s)
            self._check_kinematics()
        except Exception:
            self.session.close()
            raise
        self.event("info", f"connected to {self.config.host}: controller {self.session.version}, "
                           f"{self.session.frequency_hz:g} Hz, PC {self.session.pc_address}, link process "
                           f"{self.session.link.scheduling if self.session.link else '-'}")

    def _wait_ack(self, seq: int, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if self._fault:
                    raise HardwareFault(self._fault)
                if self._last is not None and self._last.ack_seq >= seq:
                    return
            time.sleep(0.005)
        raise HardwareFault(f"the control script did not acknowledge command {seq} within {timeout_s:g} s")

    def _check_kinematics(self) -> None:
        """The configured model (UR5 or UR5e) with the configured TCP must put the TCP where
        the controller does; when it does not, the message says whether another model fits."""
        time.sleep(3 * self.session.period_s)
        with self._lock:
            s = self._last
        assert s is not None
        err = self._model_error(self.kinematics, s)
        if err <= self.config.kinematics_tolerance_m:
            return
        name = self.config.robot_model
        fits = [m for m in ROBOT_MODELS if m != name
                and self._model_error(Ur5Kinematics(self.config.tcp2flange, robot_model=m), s)
                <= self.config.kinematics_tolerance_m]
        hint = (f"the {fits[0].upper()} model fits: set robot.settings.ur.robot_model: {fits[0]}" if fits else
                "no model fits with this TCP: check robot.settings.ur.tcp against the TCP on the controller")
        raise HardwareFault(
            f"kinematics check: the driver's {name.upper()} model puts the TCP {err * 1000:.1f} mm from where the "
            f"controller reports it (tolerance {self.config.kinematics_tolerance_m * 1000:.1f} mm); {hint}")

    @staticmethod
    def _model_error(kinematics: Ur5Kinematics, s: Sample) -> float:
        return float(np.linalg.norm(kinematics.tcp2base(s.q)[:3, 3] - s.tcp[:3]))

    def close(self) -> None:
        """End the control script cleanly, close every connection. Idempotent."""
        with self._lock:
            if self.session.link is not None and self.session.link.alive and self._fault is None:
                self._enqueue(fr.Mode.END, [], motion=False)
        if self.session.link is not None and self.session.link.alive:
            time.sleep(0.05)  # the END frame goes out with the next packages
        self.session.close()
        if self.camera is not None:
            self.camera.close()
        if self.ft_sensor is not None:
            self.ft_sensor.close()

    def event(self, level: str, text: str) -> None:
        self.events.append((level, text))

    # ------------------------------------------------------------------ Robot API
    @property
    def limits(self) -> SafetyLimits:
        return self._limits

    @property
    def tcp2flange(self) -> FloatArray:
        return self.kinematics.tcp2flange.copy()

    @property
    def fault(self) -> str | None:
        return self._fault

    def state(self) -> RobotState:
        link = self.session.link
        if link is not None:
            link.refresh()  # the newest package, even between those that wake the link thread
        with self._lock:
            s = self._last
            if s is None:
                raise HardwareFault("no state from the controller yet (connect() first)")
            tcp = pose_matrix(s.tcp)
            return RobotState(
                time_s=s.time_s, q_rad=s.q.copy(), qd_radps=s.qd.copy(), tcp2base=tcp,
                tcp_twist_base=s.tcp_speed.copy(), wrench_tcp=self._wrench_tcp(s, tcp), motion=self._status,
                protective_stop=bool(self._latched) or self._controller_ps, fault=self._fault,
                stop_cause=self._cause if self._status in (MotionStatus.STOPPED, MotionStatus.PROTECTIVE_STOP)
                else None, stop_reason=self._reason)

    def move_linear(self, tcp2base: FloatArray, speed_mps: float, accel_mps2: float,
                    stop_on_force_n: float | None = None) -> None:
        self._validator().move_linear(tcp2base, speed_mps, accel_mps2, stop_on_force_n)
        k = self.config.speed_scale
        self._motion(fr.Mode.MOVEL, [*pose_vector(np.asarray(tcp2base, float)), accel_mps2 * k, speed_mps * k,
                                     stop_on_force_n or 0.0], stop_on_force_n)

    def move_joints(self, q_rad: FloatArray, speed_radps: float, accel_radps2: float) -> None:
        self._validator().move_joints(q_rad, speed_radps, accel_radps2)
        k = self.config.speed_scale
        self._joint_accel = accel_radps2 * k
        self._motion(fr.Mode.MOVEJ, [*np.asarray(q_rad, float), accel_radps2 * k, speed_radps * k], None)

    def move_velocity(self, twist_base: FloatArray, accel_mps2: float, stop_on_force_n: float | None = None) -> None:
        self._validator().move_velocity(twist_base, accel_mps2, stop_on_force_n)
        k = self.config.speed_scale
        twist = np.asarray(twist_base, float) * k
        self._motion(fr.Mode.SPEEDL, [*twist, accel_mps2 * k, stop_on_force_n or 0.0], stop_on_force_n)

    def servo_joints(self, q_rad: FloatArray, lookahead_s: float = 0.1, gain: float = 300.0) -> None:
        """Stream one joint setpoint (servoj at the controller rate; call every cycle). The
        step from the last setpoint must respect ``max_joint_speed_radps``. Non-blocking."""
        q = np.asarray(q_rad, float)
        lim.check_joint_target(q, self.kinematics.q_min_rad, self.kinematics.q_max_rad)
        lim.check_workspace(self._limits, self.kinematics.tcp2base(q)[:3, 3], "servo target TCP")
        with self._lock:
            ref = self._last.target_q if self._last is not None else q
        step_s = self.session.period_s * 2
        msg = lim.joint_rates_violation(self._limits, (q - ref) / step_s, "servo_joints")
        if msg:
            raise LimitViolation(msg)
        self._motion(fr.Mode.SERVOJ, [*q, lookahead_s, gain], None)

    def stop(self, decel_mps2: float | None = None) -> None:
        if decel_mps2 is not None and (not math.isfinite(decel_mps2) or decel_mps2 <= 0):
            raise LimitViolation(f"decel_mps2 must be > 0 m/s^2 or None, got {decel_mps2!r}")
        with self._lock:
            self._deferred = None
            if self._controller_ps or self._latched:  # stopped already; a held motion is dropped
                self._status, self._cause = MotionStatus.PROTECTIVE_STOP, StopCause.PROTECTIVE_STOP
                return
            if self._status is not MotionStatus.MOVING:
                if self._status is not MotionStatus.PROTECTIVE_STOP:
                    self._status = MotionStatus.STOPPED
                return
            decel = min(decel_mps2 or self._limits.max_tcp_accel_mps2, self._limits.max_tcp_accel_mps2)
            self._issue_stop(decel, StopCause.COMMANDED, "stop() was called", urgent=False)

    def zero_ft(self) -> None:
        with self._lock:
            s = self._last
            if s is None:
                raise HardwareFault("no state from the controller yet")
            if self.config.ft_source == "tcp_force":
                self._interim_offset = s.wrench.copy()
                self._zero_seq = self._enqueue(fr.Mode.ZERO_FT, [], motion=False)
            else:
                self._pc_offset = self._raw_wrench_tcp(s, pose_matrix(s.tcp))

    def reset_protective_stop(self) -> None:
        with self._lock:
            if self._latched and not self._controller_ps:
                self.event("warning", f"driver protective stop cleared ({self._latched})")
                self._latched = ""
                self._status = MotionStatus.STOPPED
                return
            if not self._controller_ps or self._reset_requested:
                return
            self._reset_requested = True
            left = max(0.0, 5.0 - (self._last.time_s - self._ps_since_s if self._last else 0.0))
            self.event("warning", f"protective stop recovery requested: waiting {left:.1f} s (5 s after the "
                                  "stop, UR's rule), then unlock, close the popup, restart the control script")
            self._recovery = threading.Thread(target=self._recover, name="ur-ps-recovery", daemon=True)
            self._recovery.start()

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self.camera is None:
            raise HardwareFault("no camera configured (robot.settings.ur.camera)")
        return self.camera.intrinsics

    def capture(self) -> CameraFrame:
        if self.camera is None:
            raise HardwareFault("no camera configured (robot.settings.ur.camera)")
        with self._lock:
            t = self._last.time_s if self._last else 0.0
        return self.camera.capture(t)

    # ------------------------------------------------------------------ extra UR commands
    def force_mode(self, task2base: FloatArray, selection: Any, wrench: Any, kind: int, limits: Any) -> None:
        """UR force mode: compliant along ``selection`` axes of the task frame, aiming at
        ``wrench`` (what the robot applies, N, N m), ``limits`` (m/s, rad/s on compliant axes)."""
        sel = [1.0 if v else 0.0 for v in selection]
        w = np.asarray(wrench, float)
        if np.linalg.norm(w[:3]) >= self._limits.max_force_n or np.linalg.norm(w[3:]) >= self._limits.max_torque_nm:
            raise LimitViolation(f"force_mode wrench {w.tolist()} exceeds max_force_n / max_torque_nm")
        speeds = np.asarray(limits, float)
        lm = self._limits
        if np.any(speeds[:3] > lm.max_tcp_speed_mps) or np.any(speeds[3:] > lm.max_tcp_angular_speed_radps):
            raise LimitViolation("force_mode speed limits exceed max_tcp_speed_mps / max_tcp_angular_speed_radps")
        lim.check_pose_matrix(task2base, "task2base")
        self._enqueue(fr.Mode.FORCE_MODE, [*pose_vector(task2base), *sel, *w, float(kind), *speeds], motion=False)

    def end_force_mode(self) -> None:
        self._enqueue(fr.Mode.END_FORCE_MODE, [], motion=False)

    def freedrive(self, on: bool) -> None:
        """Hand guiding on/off (for recording demonstrations)."""
        self._enqueue(fr.Mode.FREEDRIVE, [1.0 if on else 0.0], motion=False)

    def set_payload(self, mass_kg: float, cog_m: Any) -> None:
        self._enqueue(fr.Mode.SET_PAYLOAD, [float(mass_kg), *map(float, cog_m)], motion=False)

    # ------------------------------------------------------------------ command plumbing
    def _validator(self) -> MotionEngine:
        """A motion engine at the measured joints: its command methods run the shared checks."""
        with self._lock:
            if self._fault:
                raise HardwareFault(f"the robot is faulted: {self._fault}")
            s = self._last
            if s is None:
                raise HardwareFault("no state from the controller yet")
            return MotionEngine(self.kinematics, self._limits, s.q)

    def _motion(self, mode: fr.Mode, params: list[float], guard: float | None) -> None:
        with self._lock:
            if self._latched or self._controller_ps:
                if self._controller_ps and self._reset_requested:
                    self._deferred = (mode, params, guard, time.monotonic())
                    self._status, self._cause, self._reason = MotionStatus.MOVING, None, ""
                    self.event("info", f"{mode.name} held until the protective stop is recovered")
                    return
                raise LimitViolation("expected no latched protective stop before a new motion command, but one is "
                                     f"latched ({self._reason}); call reset_protective_stop() first")
            self._start_motion(mode, params, guard)

    def _start_motion(self, mode: fr.Mode, params: list[float], guard: float | None) -> None:
        seq = self._enqueue(mode, params, motion=True)
        self._motion_seq, self._motion_kind, self._guard_n, self._guard_count = seq, mode, guard, 0
        self._status, self._cause, self._reason, self._pending_cause = MotionStatus.MOVING, None, "", None

    def _enqueue(self, mode: fr.Mode, params: list[float], motion: bool, urgent: bool = False) -> int:
        """Encode a frame (the only place frames are made) and hand it to the link process,
        which sends it to the control script at once. Returns its sequence number."""
        with self._lock:
            if self._fault:
                raise HardwareFault(f"the robot is faulted: {self._fault}")
            self._seq += 1
            frame = fr.encode(self.config.receive_timeout_ms, self._seq, mode, params)
            self._sent_at[self._seq] = time.monotonic()
            link = self.session.link
            if link is None or not link.alive:
                self._queue.append((self._seq, frame, motion))  # kept (tests read it); nothing to send to
            else:
                if motion:
                    link.watch(0.0, 0.0, 0.0)  # every package until the next one sets the motion's levels
                link.send(frame, motion, urgent)
            return self._seq

    def _issue_stop(self, decel: float, cause: StopCause, reason: str, urgent: bool) -> None:
        seq = self._enqueue(fr.Mode.STOP, [decel, max(self._joint_accel, 0.5)], motion=True, urgent=urgent)
        self._motion_seq, self._motion_kind, self._guard_n = seq, fr.Mode.STOP, None
        self._pending_cause = (cause, reason)

    # ------------------------------------------------------------------ per package (link thread)
    def _on_sample(self, s: Sample) -> bytes | None:
        with self._lock:
            self._last = s
            if s.ack_seq in self._sent_at:
                latency = s.received_s - self._sent_at.pop(s.ack_seq)
                self.ack_latencies_s.append(latency)
                for k in [k for k in self._sent_at if k < s.ack_seq]:
                    del self._sent_at[k]
            if self._interim_offset is not None and s.ack_seq >= self._zero_seq:
                self._interim_offset = None
            self._safety(s)
            self._progress(s)
            if self._fault is None and not self._controller_ps:
                self._limits_check(s)
            self._set_watch()
            return None  # frames went to the link process when they were made

    def _set_watch(self) -> None:
        """Tell the link which packages must wake the driver: every one when the F/T is
        external (not in the package); else those whose raw |F| / |M| could exceed the limits,
        or the guard of a guarded motion, once this driver's F/T offsets are taken off (norms,
        so any frame; 10% margin), and at least one per ``MOTION_TICK_S`` during a motion
        (braking distance, progress) or per ``HEARTBEAT_S`` at rest. Caller holds the lock."""
        link = self.session.link
        if link is None:
            return
        moving = self._status is MotionStatus.MOVING
        guard = self._guard_n if moving and self._motion_kind in (fr.Mode.MOVEL, fr.Mode.SPEEDL) else None
        offset = self._interim_offset if self._interim_offset is not None else self._pc_offset
        if offset is not self._watch_offset or guard != self._watch_guard:  # offsets are replaced, not changed
            f_off, m_off = _norm3(offset[:3]), _norm3(offset[3:])
            force = self._limits.max_force_n if guard is None else min(self._limits.max_force_n, guard)
            self._watch_levels = (max(0.0, 0.9 * (force - f_off)),
                                  max(0.0, 0.9 * (self._limits.max_torque_nm - m_off)))
            self._watch_offset, self._watch_guard = offset, guard
        tick = 0.0 if self.config.ft_source == "external" else MOTION_TICK_S if moving else HEARTBEAT_S
        link.watch(tick, *self._watch_levels)

    def _safety(self, s: Sample) -> None:
        if (s.safety_bits & _ESTOP_BITS or s.safety_mode in (6, 7)) and self._fault is None:
            self._set_fault(f"emergency stop (safety mode {rt.SAFETY_MODE_NAMES.get(s.safety_mode, s.safety_mode)}): "
                            "the arm stopped; release the emergency stop, power on and release the brakes")
            return
        ps = bool(s.safety_bits & (1 << rt.SAFETY_BIT_PROTECTIVE_STOP)) or s.safety_mode == rt.SAFETY_PROTECTIVE_STOP
        if ps and not self._controller_ps:
            self._controller_ps, self._ps_since_s = True, s.time_s
            self.session.script_expected = False
            self._status, self._cause = MotionStatus.PROTECTIVE_STOP, StopCause.PROTECTIVE_STOP
            self._reason = "controller protective stop (safety mode PROTECTIVE_STOP)"
            self.event("error", f"{self._reason} at controller time {s.time_s:.3f} s; recovery: "
                                "reset_protective_stop() waits 5 s, unlocks and restarts the control script")
            return
        running = bool(s.robot_bits & (1 << rt.ROBOT_BIT_PROGRAM_RUNNING))
        if self.session.script_expected and not running and not self._controller_ps and self._fault is None:
            why = "it braked: no command within its receive timeout" if s.result == 4 else "see the controller log"
            last = self.session.last_messages()
            self._set_fault(f"the control script stopped on the controller ({why}){': ' + last if last else ''}")

    def _progress(self, s: Sample) -> None:
        if self._status is not MotionStatus.MOVING or self._deferred is not None:
            return
        if s.done_seq != self._motion_seq or self._motion_seq == 0:
            return
        if self._pending_cause is not None:
            cause, reason = self._pending_cause
            self._status = MotionStatus.PROTECTIVE_STOP if cause is StopCause.PROTECTIVE_STOP else MotionStatus.STOPPED
            self._cause, self._reason = cause, reason
        elif s.result == 3:
            self._status, self._cause = MotionStatus.STOPPED, StopCause.FORCE_GUARD
            self._reason = f"force guard: |F|={s.guard_force_n:.1f} N > {self._guard_n or 0.0:.1f} N"
        elif s.result == 1:
            self._status = MotionStatus.DONE
        elif s.result in (2, 5):
            self._status, self._cause, self._reason = MotionStatus.STOPPED, StopCause.COMMANDED, "stop() was called"
        self._guard_n = None

    def _limits_check(self, s: Sample) -> None:
        if self.config.ft_source == "tcp_force":  # |F| and |M| at the TCP: the same in any orientation
            w = s.wrench - self._interim_offset if self._interim_offset is not None else s.wrench
        else:
            w = self._wrench_tcp(s, pose_matrix(s.tcp))
        msg = lim.wrench_violation(self._limits, w)
        if msg and not self._latched:
            self._latched = msg
            self._status, self._cause, self._reason = MotionStatus.PROTECTIVE_STOP, StopCause.PROTECTIVE_STOP, msg
            self.event("error", f"driver protective stop: {msg}")
            self._issue_stop(self._limits.max_tcp_accel_mps2, StopCause.PROTECTIVE_STOP, msg, urgent=True)
            return
        if self._status is not MotionStatus.MOVING:
            return
        if self._guard_n is not None and self._motion_kind in (fr.Mode.MOVEL, fr.Mode.SPEEDL):
            force = _norm3(w[:3])
            self._guard_count = self._guard_count + 1 if force > self._guard_n else 0
            if self._guard_count >= _GUARD_BACKUP_PACKETS:  # the script did not stop it: the PC does
                reason = f"force guard: |F|={force:.1f} N > {self._guard_n:.1f} N (stopped by the PC)"
                self._issue_stop(self._limits.max_tcp_accel_mps2, StopCause.FORCE_GUARD, reason, urgent=True)
        if self._motion_kind is fr.Mode.SPEEDL:
            vx, vy, vz = s.tcp_speed[:3].tolist()
            # braking distance, plus the travel until the next check (at most MOTION_TICK_S and
            # one controller period away)
            k = (math.sqrt(vx * vx + vy * vy + vz * vz) / (2 * self._limits.max_tcp_accel_mps2) + MOTION_TICK_S
                 + self.session.period_s)
            x, y, z = s.tcp[:3].tolist()
            ahead = (x + vx * k, y + vy * k, z + vz * k)
            msg = lim.workspace_violation(self._limits, ahead, "velocity motion TCP (with its braking distance)")
            if msg:
                self._latched = msg
                self._status, self._cause, self._reason = MotionStatus.PROTECTIVE_STOP, StopCause.PROTECTIVE_STOP, msg
                self.event("error", f"driver protective stop: {msg}")
                self._issue_stop(self._limits.max_tcp_accel_mps2, StopCause.PROTECTIVE_STOP, msg, urgent=True)

    def _on_link_fault(self, text: str) -> None:
        with self._lock:
            lost = "command channel" in text
            if lost and (self._controller_ps or not self.session.script_expected or self._fault):
                return  # the program stopped with a protective stop, or is being restarted: expected
            self._set_fault(text)

    def _set_fault(self, text: str) -> None:
        if self._fault is None:
            self._fault = text
            self.event("error", f"hardware fault: {text}")
        if self._status is MotionStatus.MOVING:
            self._status, self._cause, self._reason = MotionStatus.STOPPED, StopCause.FAULT, text

    # ------------------------------------------------------------------ wrench
    def _raw_wrench_tcp(self, s: Sample, tcp: FloatArray) -> FloatArray:
        if self.config.ft_source == "external" and self.ft_sensor is not None:
            return np.asarray(self.ft_sensor.read()[1], float)
        base = s.raw_wrench if (self.config.ft_source == "raw_wrench" and s.raw_wrench is not None) else s.wrench
        return _to_tcp(base, tcp)

    def _wrench_tcp(self, s: Sample, tcp: FloatArray) -> FloatArray:
        if self.config.ft_source == "tcp_force":
            base = s.wrench - self._interim_offset if self._interim_offset is not None else s.wrench
            return _to_tcp(base, tcp)
        return self._raw_wrench_tcp(s, tcp) - self._pc_offset

    # ------------------------------------------------------------------ protective stop recovery
    def _recover(self) -> None:
        try:
            self._recover_steps()
        except HardwareFault as exc:
            with self._lock:
                self._set_fault(f"protective stop recovery failed: {exc}")
        finally:
            with self._lock:
                self._reset_requested = False

    def _recover_steps(self) -> None:
        deadline = time.monotonic() + 30.0
        while True:  # 5 s after the stop, on the controller's clock
            with self._lock:
                waited = (self._last.time_s if self._last else 0.0) - self._ps_since_s
                if self._fault:
                    raise HardwareFault(self._fault)
            if waited >= 5.05:
                break
            if time.monotonic() > deadline:
                raise HardwareFault("the controller clock did not advance while waiting 5 s")
            time.sleep(0.05)
        for _ in range(10):
            ok, reply = self.session.dashboard_call("unlock_protective_stop")
            self.event("info", f"dashboard: unlock protective stop -> {reply}")
            if ok:
                break
            time.sleep(0.5)
        else:
            raise HardwareFault(f"the controller refused to unlock the protective stop: {reply}")
        self.event("info", f"dashboard: close safety popup -> {self.session.dashboard_call('close_safety_popup')}")
        while True:
            with self._lock:
                s = self._last
                normal = s is not None and s.safety_mode == rt.SAFETY_NORMAL
            if normal:
                break
            if time.monotonic() > deadline:
                raise HardwareFault("the safety status did not return to NORMAL after the unlock")
            time.sleep(0.02)
        self.session.restart_script()
        with self._lock:
            self._controller_ps = False
            self._latched = ""
            self._status, self._cause, self._reason = MotionStatus.STOPPED, StopCause.PROTECTIVE_STOP, \
                "recovered from a protective stop"
            self.event("warning", "protective stop recovered: unlocked, control script restarted")
            deferred, self._deferred = self._deferred, None
            if deferred is not None:
                mode, params, guard, _ = deferred
                self._start_motion(mode, params, guard)
