"""Backend-neutral motion engine: validates commands against the limits and turns them into a
joint setpoint at any requested time (pinocchio IK for Cartesian motions).

Both the kinematic mock and the PyBullet cell own one :class:`MotionEngine` and call
:meth:`MotionEngine.advance` once per control tick; the cell tracks the setpoint with its joint
controllers, the mock takes it as the measured state. Force guards and protective stops are
decided by the backend (it has the measurements) and reported back with
:meth:`MotionEngine.guard_stop` and :meth:`MotionEngine.protective_stop`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hardware import limits as lim
from hardware.errors import LimitViolation, UnreachableError
from hardware.interface import MotionStatus, SafetyLimits, StopCause
from hardware.kinematics import Ur5Kinematics
from hardware.trajectory import Brake, JointPath, LinearPath, Trapezoid, TwistRamp, integrate_twist
from hardware.transforms import FloatArray

_SAMPLE_STEP_M = 0.005
_MAX_SAMPLES = 60
_MAX_JOINT_JUMP_RAD = 0.35


@dataclass
class _Segment:
    kind: str  # "linear" | "joint" | "velocity"
    t0_s: float
    profile: Trapezoid | Brake | None = None
    path: LinearPath | JointPath | None = None
    ramp: TwistRamp | None = None
    braking: bool = False
    stop_status: MotionStatus = MotionStatus.STOPPED


class MotionEngine:
    """Turns non-blocking motion commands into joint setpoints.

    Args:
        kinematics: UR5 model with the TCP offset of the tool.
        limits: safety limits checked on every command.
        q0_rad: initial joint angles, rad, shape (6,).
    """

    def __init__(self, kinematics: Ur5Kinematics, limits: SafetyLimits, q0_rad: FloatArray):
        self.kin = kinematics
        self.limits = limits
        self.time_s = 0.0
        self.q_cmd = np.asarray(q0_rad, float).copy()
        self.tcp_cmd = kinematics.tcp2base(self.q_cmd)
        self.twist_cmd = np.zeros(6)
        self.status = MotionStatus.IDLE
        self.protective_stop_latched = False
        self.stop_reason: str | None = None
        self.stop_cause: StopCause | None = None
        self.guard_force_n: float | None = None
        self.check_paths = True
        """Check a whole path (workspace, joint rates, continuity; up to 60 IK solves) before a
        move starts. A real-time controller that received an already checked move (the UR
        emulator) turns it off; an IK failure on the way is still a protective stop."""
        self._seg: _Segment | None = None
        self._lin_per_rad_m = limits.max_tcp_speed_mps / limits.max_tcp_angular_speed_radps

    # ------------------------------------------------------------------ commands
    def _refuse_if_latched(self) -> None:
        if self.protective_stop_latched:
            raise LimitViolation(
                "expected no latched protective stop before a new motion command, but one is "
                f"latched ({self.stop_reason}); call reset_protective_stop() first"
            )

    def move_linear(
        self, tcp2base: FloatArray, speed_mps: float, accel_mps2: float,
        stop_on_force_n: float | None = None,
    ) -> None:
        """Validate and start a straight TCP move (see ``Robot.move_linear``)."""
        self._refuse_if_latched()
        goal = lim.check_pose_matrix(tcp2base)
        lim.check_tcp_speed(self.limits, speed_mps, accel_mps2)
        lim.check_workspace(self.limits, goal[:3, 3])
        self._check_guard(stop_on_force_n)
        path = LinearPath(self.tcp_cmd, goal, self._lin_per_rad_m)
        if self.check_paths:
            self._validate_linear(path, speed_mps)
        self._start(_Segment("linear", self.time_s, Trapezoid(path.length, speed_mps, accel_mps2),
                             path), stop_on_force_n)

    def move_joints(self, q_rad: FloatArray, speed_radps: float, accel_radps2: float) -> None:
        """Validate and start a joint-space move (see ``Robot.move_joints``)."""
        self._refuse_if_latched()
        lim.check_joint_target(q_rad, self.kin.q_min_rad, self.kin.q_max_rad)
        lim.check_joint_speed(self.limits, speed_radps, accel_radps2)
        q1 = np.asarray(q_rad, float)
        lim.check_workspace(self.limits, self.kin.tcp2base(q1)[:3, 3], "final TCP position")
        path = JointPath(self.q_cmd, q1)
        profile = Trapezoid(path.length, speed_radps, accel_radps2)
        if self.check_paths:
            self._validate_joint_path(path, profile)
        self._start(_Segment("joint", self.time_s, profile, path), None)

    def _validate_joint_path(self, path: JointPath, profile: Trapezoid) -> None:
        """The TCP along a joint move: inside the workspace, and never faster than
        ``max_tcp_speed_mps`` at the profile's peak joint speed (sampled every ~0.05 rad)."""
        if path.length <= 0.0:
            return
        rate = (path.q1 - path.q0) / path.length  # dq/ds, the profile runs s from 0 to length
        n = int(min(max(2, math.ceil(path.length / 0.05) + 1), 60))
        worst = 0.0
        for u in np.linspace(0.0, 1.0, n):
            q = path.q(float(u))
            lim.check_workspace(self.limits, self.kin.tcp2base(q)[:3, 3], f"TCP on the joint path ({u:.0%})")
            worst = max(worst, float(np.linalg.norm(self.kin.jacobian_tcp(q)[:3] @ rate)))
        tcp_peak = worst * profile.peak_speed
        if tcp_peak > self.limits.max_tcp_speed_mps:
            safe = self.limits.max_tcp_speed_mps / worst
            raise LimitViolation(
                f"joint move: the TCP would reach {tcp_peak:.3f} m/s, above max_tcp_speed_mps "
                f"{self.limits.max_tcp_speed_mps:g} m/s; use speed_radps <= {safe:.3f} rad/s")

    def move_velocity(
        self, twist_base: FloatArray, accel_mps2: float, stop_on_force_n: float | None = None
    ) -> None:
        """Validate and start a Cartesian velocity motion (see ``Robot.move_velocity``)."""
        self._refuse_if_latched()
        lim.check_twist(self.limits, twist_base, accel_mps2)
        self._check_guard(stop_on_force_n)
        ramp = TwistRamp(self.twist_cmd.copy(), np.asarray(twist_base, float).copy(), accel_mps2,
                         accel_mps2 / self._lin_per_rad_m)
        self._start(_Segment("velocity", self.time_s, ramp=ramp), stop_on_force_n)

    def servo(self, q_rad: FloatArray) -> None:
        """Take one streamed joint setpoint (a controller's ``servoj``): the running motion is
        replaced and the setpoint jumps to ``q_rad`` (6,), rad; the caller bounds the step.
        Status MOVING until the next command or ``stop()`` (which then holds at once)."""
        self._refuse_if_latched()
        lim.check_joint_target(q_rad, self.kin.q_min_rad, self.kin.q_max_rad)
        self._seg = None
        self.hold_at(q_rad)
        self.twist_cmd = np.zeros(6)
        self.guard_force_n = None
        self.stop_reason = None
        self.stop_cause = None
        self.status = MotionStatus.MOVING

    def stop(self, decel_mps2: float | None = None) -> None:
        """Brake the running motion along its path; STOPPED once at rest. Idempotent.

        Cartesian motions brake at ``decel_mps2`` (None: ``max_tcp_accel_mps2``); joint moves
        brake at their own joint acceleration."""
        if decel_mps2 is not None and (not np.isfinite(decel_mps2) or decel_mps2 <= 0):
            raise LimitViolation(f"decel_mps2 must be > 0 m/s^2 or None, got {decel_mps2!r}")
        decel = self.limits.max_tcp_accel_mps2 if decel_mps2 is None else decel_mps2
        if self.status is MotionStatus.MOVING and (self._seg is None or not self._seg.braking):
            self.stop_cause, self.stop_reason = StopCause.COMMANDED, "stop() was called"
        self._brake(self.time_s, decel, MotionStatus.STOPPED)

    def guard_stop(self, at_time_s: float, force_n: float, guard_n: float) -> None:
        """Backend report: the force guard ``guard_n`` (N) of the motion fired at
        ``at_time_s`` with |F| = ``force_n``. The motion brakes at the maximum deceleration
        and ends as STOPPED (also when the engine had already reached the target: the
        backend's physics lags the setpoint by up to one control period)."""
        self.stop_reason = f"force guard: |F|={force_n:.1f} N > {guard_n:.1f} N"
        self.stop_cause = StopCause.FORCE_GUARD
        self.guard_force_n = None
        self._brake(at_time_s, self.limits.max_tcp_accel_mps2, MotionStatus.STOPPED)

    def protective_stop(self, reason: str) -> None:
        """Latch a protective stop: the setpoint freezes where it is now."""
        self.protective_stop_latched = True
        self.stop_reason = reason
        self.stop_cause = StopCause.PROTECTIVE_STOP
        self.guard_force_n = None
        self._seg = None
        self.twist_cmd = np.zeros(6)
        self.status = MotionStatus.PROTECTIVE_STOP

    def reset_protective_stop(self) -> None:
        """Clear the latch; the robot stays where it is, status becomes STOPPED."""
        if self.protective_stop_latched:
            self.protective_stop_latched = False
            self.status = MotionStatus.STOPPED

    def hold_at(self, q_rad: FloatArray) -> None:
        """Reset the setpoint to ``q_rad`` (e.g. the measured joints after a protective stop)."""
        self.q_cmd = np.asarray(q_rad, float).copy()
        self.tcp_cmd = self.kin.tcp2base(self.q_cmd)

    # ------------------------------------------------------------------ time
    def advance(self, t_s: float) -> FloatArray:
        """Move the setpoint to absolute time ``t_s`` (>= last) and return ``q_cmd`` (6,)."""
        dt = t_s - self.time_s
        self.time_s = t_s
        seg = self._seg
        if seg is None:
            self.twist_cmd = np.zeros(6)
            return self.q_cmd
        if seg.kind == "velocity":
            self._advance_velocity(seg, dt)
        else:
            self._advance_path(seg)
        return self.q_cmd

    def _advance_path(self, seg: _Segment) -> None:
        assert seg.profile is not None and seg.path is not None
        local_t = self.time_s - seg.t0_s
        s, v = seg.profile.sample(local_t)
        length = seg.path.length
        u = s / length if length > 0 else 1.0
        if isinstance(seg.path, LinearPath):
            pose = seg.path.pose(u)
            try:
                self.q_cmd = self.kin.ik(pose, self.q_cmd).q_rad
            except UnreachableError as exc:
                self.protective_stop(f"IK failed on the commanded path: {exc}")
                return
            self.tcp_cmd = pose
            self.twist_cmd = seg.path.twist(v / length if length > 0 else 0.0)
        else:
            self.q_cmd = seg.path.q(u)
            self.tcp_cmd = self.kin.tcp2base(self.q_cmd)
            qd = (seg.path.q1 - seg.path.q0) * (v / length if length > 0 else 0.0)
            self.twist_cmd = self.kin.jacobian_tcp(self.q_cmd) @ qd
        if local_t >= seg.profile.duration_s:
            self._finish(MotionStatus.STOPPED if seg.braking else MotionStatus.DONE)

    def _advance_velocity(self, seg: _Segment, dt: float) -> None:
        assert seg.ramp is not None
        local_t = self.time_s - seg.t0_s
        twist = seg.ramp.sample(local_t - 0.5 * dt)
        pose = integrate_twist(self.tcp_cmd, twist, dt)
        msg = lim.workspace_violation(self.limits, pose[:3, 3], "velocity motion TCP")
        if msg:
            self.protective_stop(msg)
            return
        try:
            q = self.kin.ik(pose, self.q_cmd).q_rad
        except UnreachableError as exc:
            self.protective_stop(f"IK failed during velocity motion: {exc}")
            return
        if dt > 0:
            msg = lim.joint_rates_violation(self.limits, (q - self.q_cmd) / dt, "velocity motion")
            if msg:
                self.protective_stop(msg)
                return
        self.q_cmd, self.tcp_cmd = q, pose
        self.twist_cmd = seg.ramp.sample(local_t)
        if seg.braking and local_t >= seg.ramp.duration_s:
            self._finish(seg.stop_status)

    # ------------------------------------------------------------------ helpers
    def _check_guard(self, stop_on_force_n: float | None) -> None:
        if stop_on_force_n is not None and not 0 < stop_on_force_n < self.limits.max_force_n:
            raise LimitViolation(
                f"stop_on_force_n must be in (0, max_force_n={self.limits.max_force_n:.1f}) N, "
                f"got {stop_on_force_n!r}"
            )

    def _start(self, seg: _Segment, guard: float | None) -> None:
        self._seg = seg
        self.guard_force_n = guard
        self.stop_reason = None
        self.stop_cause = None
        self.status = MotionStatus.MOVING

    def _finish(self, status: MotionStatus) -> None:
        self._seg = None
        self.twist_cmd = np.zeros(6)
        self.guard_force_n = None
        self.status = status

    def _brake(self, at_time_s: float, decel: float, status: MotionStatus) -> None:
        seg = self._seg
        if seg is None:
            if self.status is not MotionStatus.PROTECTIVE_STOP:
                self.status = status
            return
        self.guard_force_n = None
        if seg.kind == "velocity":
            # the pose is integrated tick by tick: brake from the current setpoint and twist
            ramp = TwistRamp(self.twist_cmd.copy(), np.zeros(6), decel, decel / self._lin_per_rad_m)
            self._seg = _Segment("velocity", self.time_s, ramp=ramp, braking=True,
                                 stop_status=status)
            return
        at = at_time_s
        assert seg.profile is not None and seg.path is not None
        s, v = seg.profile.sample(at - seg.t0_s)
        if seg.braking and isinstance(seg.profile, Brake):
            decel = max(decel, seg.profile.decel)
        if seg.kind == "joint" and isinstance(seg.profile, Trapezoid):
            decel = seg.profile.accel
        self._seg = _Segment(seg.kind, at, Brake(s, v, decel), seg.path, braking=True,
                             stop_status=status)

    def _validate_linear(self, path: LinearPath, speed_mps: float) -> None:
        """IK every ``_SAMPLE_STEP_M`` along the path: no joint jump (a branch change or a
        singularity), joint rates within the limits at the peak speed. Each solve is seeded
        with the previous sample's joints moved on by its rates over one sample (a first-order
        prediction), then refined by undamped Newton steps (:meth:`Ur5Kinematics.ik_near`: one
        or two, to 1e-7 m / rad). Blocks ~50-100 us a sample."""
        n = int(min(_MAX_SAMPLES, max(2, np.ceil(path.length / _SAMPLE_STEP_M) + 1)))
        q = self.q_cmd
        u_rate = speed_mps / path.length if path.length > 0 else 0.0
        peak_twist = path.twist(u_rate) if path.length > 0 else np.zeros(6)
        lead_s = 1.0 / ((n - 1) * u_rate) if u_rate > 0 else 0.0  # time at the peak speed between samples
        qd: Any = np.zeros(6)  # joint rates (rad/s) at the peak speed, last sample
        for u in np.linspace(0.0, 1.0, n)[1:]:
            pose = path.pose(float(u))
            q_next = self.kin.ik_near(pose, q + qd * lead_s)
            jump = float(np.max(np.abs(q_next - q)))
            if jump > _MAX_JOINT_JUMP_RAD:
                raise LimitViolation(
                    f"expected a continuous joint path for the linear move to "
                    f"{np.round(path.goal[:3, 3], 4).tolist()} m, but at {u:.0%} of it a joint "
                    f"jumps by {jump:.2f} rad (a singularity or a branch change); "
                    "use move_joints first"
                )
            jac = self.kin.jacobian_tcp(q_next)
            try:
                qd = np.linalg.solve(jac, peak_twist)  # 6 x 6: a third of least squares' time
            except np.linalg.LinAlgError:  # exactly singular: the least-norm rates
                qd = np.linalg.lstsq(jac, peak_twist, rcond=None)[0]
            msg = lim.joint_rates_violation(self.limits, qd, f"the linear move at {u:.0%}")
            if msg:
                raise LimitViolation(msg)
            q = q_next
