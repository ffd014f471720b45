"""The simulated UR5 controller: the :class:`~hardware.interface.Robot` the cell exposes.

Per control tick (:meth:`SimRobot.control_tick`, called by ``ChargingCell.step``) the shared
motion engine produces joint setpoints at the controller's own rate (125 Hz, like a UR CB3,
whatever the mission's control rate; pinocchio IK for Cartesian motions); each physics substep
sends the linearly interpolated setpoint to PyBullet's joint position motors (UR5 effort
limits), applies the mount springs, steps the physics and checks the force guard and the
protective-stop limits on the filtered F/T reading, i.e. at the physics rate. Measured state
(joints, F/T with noise) is sampled once per tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pybullet as p

from hardware import limits as lim
from hardware.capabilities import PendingFrame, ReadyFrame
from hardware.engine_robot import EngineRobot
from hardware.interface import (
    CameraFrame,
    CameraIntrinsics,
    MotionStatus,
    RobotState,
    SafetyLimits,
)
from hardware.kinematics import Ur5Kinematics
from hardware.motion import MotionEngine
from hardware.sim.tool import CompliantTool
from hardware.transforms import FloatArray

CONTROLLER_STEPS = 8
"""Physics steps per cycle of the simulated controller (8 ms at 1 kHz: a UR CB3's 125 Hz)."""


class SimRobot(EngineRobot):
    """UR5 of the PyBullet cell. Construct through :class:`hardware.sim.cell.ChargingCell`.

    Args:
        client, robot, arm_ids: PyBullet ids; tool: the tool runtime; kinematics: model with
        the nominal TCP; limits: safety limits; physics_dt_s: physics step, s;
        noise_std: (force N, torque N m) noise per reading; rng: noise generator;
        capture_fn: renders a camera frame; intrinsics: camera intrinsics; gains: (kp, kd).
    """

    def __init__(self, client: int, robot: int, arm_ids: list[int], tool: CompliantTool,
                 kinematics: Ur5Kinematics, limits: SafetyLimits, physics_dt_s: float,
                 noise_std: tuple[float, float], rng: np.random.Generator,
                 capture_fn: Callable[[], CameraFrame], intrinsics: CameraIntrinsics,
                 gains: tuple[float, float]) -> None:
        self.client, self.body, self.arm_ids = client, robot, arm_ids
        self.tool, self.kinematics, self._limits = tool, kinematics, limits
        self.dt = physics_dt_s
        self._noise_std, self._rng = noise_std, rng
        self._capture_fn, self._intrinsics = capture_fn, intrinsics
        self._effort = kinematics.effort_limit_nm.tolist()
        self._kp = [gains[0]] * 6
        self._kd = [gains[1]] * 6
        self._q, self._qd = self._read_joints()
        self._kinematics_of: np.ndarray | None = None  # the joint array _tcp and _twist belong to
        self._tcp = np.eye(4)
        self._twist = np.zeros(6)
        self.engine = MotionEngine(kinematics, limits, self._q)
        self._q_sent = self._q.copy()
        self._wrench_offset = np.zeros(6)
        self._wrench_raw = np.zeros(6)  # biased, noisy, un-zeroed (TCP frame)
        self.reading_filter: Callable[[FloatArray, float], FloatArray] | None = None
        """Turns the measured F/T reading (biased, TCP frame, (6,) N and N m) at a time (s) into
        the reported one, which the force guard of guarded moves also sees (a sensor fault), or
        None. The protective stop always acts on the physical wrench."""
        self.peak_force_n = 0.0
        """Largest physical |F| at the TCP (zeroed reading, no sensor fault) seen by the
        protective-stop check at any physics step, N."""
        self.time_s = 0.0
        self.request_frame_fn: Callable[[], PendingFrame] | None = None
        """Requests a frame without waiting (the cell's render process), or None: render at once."""

    def _read_joints(self) -> tuple[FloatArray, FloatArray]:
        states = p.getJointStates(self.body, self.arm_ids, physicsClientId=self.client)
        return (np.array([s[0] for s in states]), np.array([s[1] for s in states]))

    # ------------------------------------------------------------------ control loop
    def control_tick(self, n_substeps: int, step_fn: Callable[[], None],
                     on_controller_cycle: Callable[[], None] | None = None) -> None:
        """Run one control period of ``n_substeps`` physics steps (``step_fn`` steps the
        world and the port). Blocks ~0.1 ms per substep.

        Like a real UR controller, the simulated one samples the motion engine's trajectory at
        its own rate (:data:`CONTROLLER_STEPS` physics steps, 125 Hz), whatever the mission's
        control rate, and interpolates between samples; ``on_controller_cycle`` runs after
        each controller cycle (the cover's detent). The force guard and the protective-stop
        limits are checked at every physics step."""
        t0 = self.time_s
        f_lim2 = self._limits.max_force_n ** 2
        m_lim2 = self._limits.max_torque_nm ** 2
        zero6 = [0.0] * 6
        q_k = self._q_sent
        frozen = self.engine.status is MotionStatus.PROTECTIVE_STOP
        k = 0
        peak2 = self.peak_force_n ** 2
        reading = self.reading_filter
        while k < n_substeps:
            k_end = min(n_substeps, k + CONTROLLER_STEPS)
            n = k_end - k
            q_from = q_k
            # The guard of the motion running in this cycle, read before the engine moves the
            # setpoint on: a move the setpoint finishes within the cycle is still travelling in
            # the physics and must stay guarded.
            guard = self.engine.guard_force_n
            g2 = math.inf if guard is None else guard * guard
            if not frozen:
                q_to = self.engine.advance(t0 + k_end * self.dt).copy()
                frozen = self.engine.status is MotionStatus.PROTECTIVE_STOP
            else:
                q_to = q_from
            qd_list = ((q_to - q_from) / (n * self.dt)).tolist()
            held = frozen
            for j in range(1, n + 1):
                if not held:
                    q_k = q_from + (j / n) * (q_to - q_from)
                p.setJointMotorControlArray(
                    self.body, self.arm_ids, p.POSITION_CONTROL, targetPositions=q_k.tolist(),
                    targetVelocities=zero6 if held else qd_list,
                    forces=self._effort, positionGains=self._kp, velocityGains=self._kd,
                    physicsClientId=self.client)
                self.tool.substep()
                step_fn()
                if frozen:
                    continue
                w = self.tool.wrench_tcp() - self._wrench_offset
                f2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
                if f2 > peak2:
                    peak2 = f2
                if f2 > f_lim2 or w[3] * w[3] + w[4] * w[4] + w[5] * w[5] > m_lim2:
                    self.engine.protective_stop(lim.wrench_violation(self._limits, w) or "F/T limit")
                    self.engine.hold_at(q_k)
                    frozen = held = True
                    continue
                if reading is not None:  # a faulty sensor misleads the guard, not the safety stop
                    wg = reading(w + self._wrench_offset, t0 + (k + j) * self.dt) - self._wrench_offset
                    f2 = wg[0] * wg[0] + wg[1] * wg[1] + wg[2] * wg[2]
                if f2 > g2 and not held:
                    # the engine brakes along the path from here, from the next controller cycle on
                    self.engine.guard_stop(t0 + (k + j) * self.dt, math.sqrt(f2), guard or 0.0)
                    self.engine.hold_at(q_k)
                    held = True
                    g2 = math.inf
            if on_controller_cycle is not None:
                on_controller_cycle()
            k = k_end
        self._q_sent = q_k.copy()
        self.time_s = t0 + n_substeps * self.dt
        self._q, self._qd = self._read_joints()
        noise = self._rng.standard_normal(6)
        noise[:3] *= self._noise_std[0]
        noise[3:] *= self._noise_std[1]
        self._wrench_raw = self.tool.wrench_tcp() + noise
        if self.reading_filter is not None:
            self._wrench_raw = self.reading_filter(self._wrench_raw, self.time_s)
        self.peak_force_n = math.sqrt(peak2)

    # ------------------------------------------------------------------ Robot API
    def state(self) -> RobotState:
        """The state after the last physics step. Blocks never. The kinematics (TCP pose and
        twist) are computed once per step however often skills, guards and telemetry ask."""
        if self._kinematics_of is not self._q:
            self._tcp = self.kinematics.tcp2base(self._q)
            self._twist = self.kinematics.jacobian_tcp(self._q) @ self._qd
            self._kinematics_of = self._q
        tcp, twist = self._tcp.copy(), self._twist.copy()
        e = self.engine
        return RobotState(time_s=self.time_s, q_rad=self._q.copy(), qd_radps=self._qd.copy(),
                          tcp2base=tcp, tcp_twist_base=twist,
                          wrench_tcp=self._wrench_raw - self._wrench_offset, motion=e.status,
                          protective_stop=e.protective_stop_latched,
                          stop_cause=e.stop_cause, stop_reason=e.stop_reason or "")

    def capture(self) -> CameraFrame:
        """A wrist camera frame of the scene now; blocks while it renders (in this process on an
        as-fast-as-possible run, in the render process on a wall-clock run)."""
        return self._capture_fn()

    def request_frame(self) -> PendingFrame:
        """A wrist camera frame exposed now, delivered later
        (:class:`hardware.capabilities.FrameRequests`): at once when the cell renders in-process
        (as fast as possible: deterministic), from the render process on a wall-clock run."""
        if self.request_frame_fn is None:
            return ReadyFrame(self._capture_fn())
        return self.request_frame_fn()
