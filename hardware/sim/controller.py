"""The simulated UR5 controller: the :class:`~hardware.interface.Robot` the cell exposes.

Per control tick (:meth:`SimRobot.control_tick`, called by ``ChargingCell.step``) the shared
motion engine produces the joint setpoint for the end of the tick (pinocchio IK for Cartesian
motions); each physics substep sends the linearly interpolated setpoint to PyBullet's joint
position motors (UR5 effort limits), applies the mount springs, steps the physics and checks
the force guard and the protective-stop limits on the filtered F/T reading, i.e. at the
physics rate. Measured state (joints, F/T with noise) is sampled once per tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pybullet as p

from hardware import limits as lim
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
        self.engine = MotionEngine(kinematics, limits, self._q)
        self._q_sent = self._q.copy()
        self._wrench_offset = np.zeros(6)
        self._wrench_raw = np.zeros(6)  # biased, noisy, un-zeroed (TCP frame)
        self.time_s = 0.0

    def _read_joints(self) -> tuple[FloatArray, FloatArray]:
        states = p.getJointStates(self.body, self.arm_ids, physicsClientId=self.client)
        return (np.array([s[0] for s in states]), np.array([s[1] for s in states]))

    # ------------------------------------------------------------------ control loop
    def control_tick(self, n_substeps: int, step_fn: Callable[[], None]) -> None:
        """Run one control period of ``n_substeps`` physics steps (``step_fn`` steps the
        world and the port). Blocks ~0.1 ms per substep."""
        t0 = self.time_s
        t1 = t0 + n_substeps * self.dt
        q_from = self._q_sent
        # The guard of the motion running during this period, read before the engine moves the
        # setpoint to t1: a move that the setpoint finishes within the period is still
        # travelling in the physics until t1 and must stay guarded.
        guard = self.engine.guard_force_n
        q_to = self.engine.advance(t1).copy()
        qd_to = (q_to - q_from) / (t1 - t0)
        frozen = self.engine.status is MotionStatus.PROTECTIVE_STOP
        f_lim2 = self._limits.max_force_n ** 2
        m_lim2 = self._limits.max_torque_nm ** 2
        g2 = math.inf if guard is None else guard * guard
        zero6 = [0.0] * 6
        qd_list = qd_to.tolist()
        q_k = q_from
        for k in range(1, n_substeps + 1):
            if not frozen:
                q_k = q_from + (k / n_substeps) * (q_to - q_from)
            p.setJointMotorControlArray(
                self.body, self.arm_ids, p.POSITION_CONTROL, targetPositions=q_k.tolist(),
                targetVelocities=zero6 if frozen else qd_list,
                forces=self._effort, positionGains=self._kp, velocityGains=self._kd,
                physicsClientId=self.client)
            self.tool.substep()
            step_fn()
            if frozen:
                continue
            w = self.tool.wrench_tcp() - self._wrench_offset
            f2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
            if f2 > f_lim2 or w[3] * w[3] + w[4] * w[4] + w[5] * w[5] > m_lim2:
                self.engine.protective_stop(lim.wrench_violation(self._limits, w) or "F/T limit")
                self.engine.hold_at(q_k)
                frozen = True
            elif f2 > g2:
                self.engine.guard_stop(t0 + k * self.dt, math.sqrt(f2), guard or 0.0)
                self.engine.hold_at(q_k)
                frozen = True
        self._q_sent = q_k.copy()
        self.time_s = t1
        self._q, self._qd = self._read_joints()
        noise = self._rng.standard_normal(6)
        noise[:3] *= self._noise_std[0]
        noise[3:] *= self._noise_std[1]
        self._wrench_raw = self.tool.wrench_tcp() + noise

    # ------------------------------------------------------------------ Robot API
    def state(self) -> RobotState:
        tcp = self.kinematics.tcp2base(self._q)
        twist = self.kinematics.jacobian_tcp(self._q) @ self._qd
        e = self.engine
        return RobotState(time_s=self.time_s, q_rad=self._q.copy(), qd_radps=self._qd.copy(),
                          tcp2base=tcp, tcp_twist_base=twist,
                          wrench_tcp=self._wrench_raw - self._wrench_offset, motion=e.status,
                          protective_stop=e.protective_stop_latched,
                          stop_cause=e.stop_cause, stop_reason=e.stop_reason or "")

    def capture(self) -> CameraFrame:
        return self._capture_fn()
