"""The one robot interface every skill uses, whatever the backend.

Frames (names follow ``a2b``: the transform taking coordinates in frame *a* to frame *b*):

- ``base``: the robot base frame (UR convention: z up, metres).
- ``flange``: the UR tool flange (``tool0`` in the URDF).
- ``tcp``: the plug tip. Its z axis points out of the plug, along the insertion direction.
  ``tcp2base`` is the pose skills command and read.
- ``camera``: the wrist camera's optical frame (OpenCV convention: z forward, x right, y down).

Wrench convention: ``wrench_tcp`` is the force and torque that the *environment exerts on the
tool*, expressed in the ``tcp`` frame, torque taken about the TCP origin:
``[Fx, Fy, Fz] in N, [Mx, My, Mz] in N m``. Pushing the plug forward against a wall gives
``Fz < 0``.

Every motion command is non-blocking: it validates the request against the safety limits
(raising :class:`LimitViolation` before anything moves), then returns at once. Progress is
read from :meth:`Robot.state` (``motion`` field). A new motion command replaces the running one.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hardware.errors import HardwareError, LimitViolation

FloatArray = NDArray[np.float64]

__all__ = [
    "CameraFrame",
    "CameraIntrinsics",
    "FloatArray",
    "HardwareError",
    "LimitViolation",
    "MotionStatus",
    "Robot",
    "RobotState",
    "SafetyLimits",
    "StopCause",
]


class MotionStatus(enum.Enum):
    """Where the last motion command stands."""

    IDLE = "idle"  #: no command since start (or since the last stop finished)
    MOVING = "moving"  #: a command is being executed
    DONE = "done"  #: the last command reached its target
    STOPPED = "stopped"  #: the last command was ended by ``stop()`` or a contact trigger
    PROTECTIVE_STOP = "protective_stop"  #: a safety limit stopped the robot


class StopCause(enum.Enum):
    """Why the last motion ended before its target (``RobotState.stop_cause``)."""

    COMMANDED = "commanded"  #: ``stop()`` was called
    FORCE_GUARD = "force_guard"  #: the move's ``stop_on_force_n`` guard fired
    PROTECTIVE_STOP = "protective_stop"  #: a safety limit (force, torque, workspace, IK) latched a stop
    FAULT = "fault"  #: a hardware fault (lost connection, emergency stop)


@dataclass(frozen=True)
class SafetyLimits:
    """Limits enforced by the hardware layer for every backend.

    Attributes:
        max_tcp_speed_mps: largest commanded TCP linear speed, m/s.
        max_tcp_accel_mps2: largest commanded TCP linear acceleration, m/s^2.
        max_tcp_angular_speed_radps: largest commanded TCP angular speed, rad/s.
        max_joint_speed_radps: largest commanded joint speed, rad/s.
        max_force_n: measured |F| above this triggers a protective stop, N.
        max_torque_nm: measured |M| above this triggers a protective stop, N m.
        workspace_min_m: lower corner of the allowed TCP box in ``base``, metres, shape (3,).
        workspace_max_m: upper corner of the allowed TCP box in ``base``, metres, shape (3,).
    """

    max_tcp_speed_mps: float = 0.25
    max_tcp_accel_mps2: float = 1.0
    max_tcp_angular_speed_radps: float = 1.0
    max_joint_speed_radps: float = 1.0
    max_force_n: float = 150.0
    max_torque_nm: float = 15.0
    workspace_min_m: tuple[float, float, float] = (-0.9, -0.9, -0.05)
    workspace_max_m: tuple[float, float, float] = (0.9, 0.9, 1.0)


@dataclass(frozen=True)
class RobotState:
    """One snapshot of the robot, as read at ``time_s``.

    Attributes:
        time_s: backend time of the reading (simulated or controller clock), s.
        q_rad: joint angles, rad, shape (6,).
        qd_radps: joint velocities, rad/s, shape (6,).
        tcp2base: TCP pose in the base frame, shape (4, 4), metres.
        tcp_twist_base: TCP velocity ``[vx, vy, vz, wx, wy, wz]`` in ``base``, m/s and rad/s.
        wrench_tcp: measured wrench (see module docstring), N and N m, shape (6,).
        motion: status of the last motion command.
        protective_stop: True while a protective stop is latched.
        fault: text of a hardware fault (lost connection, emergency stop), else None.
        stop_cause: why the last motion ended early (``motion`` is STOPPED or
            PROTECTIVE_STOP), else None (moving, done, idle).
        stop_reason: the backend's text for ``stop_cause`` (e.g. ``"force guard: |F|=5.2 N >
            5.0 N"``), else ``""``.
    """

    time_s: float
    q_rad: FloatArray
    qd_radps: FloatArray
    tcp2base: FloatArray
    tcp_twist_base: FloatArray
    wrench_tcp: FloatArray
    motion: MotionStatus
    protective_stop: bool = False
    fault: str | None = None
    stop_cause: StopCause | None = None
    stop_reason: str = ""


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the wrist camera.

    Attributes:
        width_px, height_px: image size, pixels.
        camera_matrix: K, shape (3, 3), pixels.
        dist_coeffs: OpenCV distortion coefficients (k1, k2, p1, p2, k3), shape (5,).
    """

    width_px: int
    height_px: int
    camera_matrix: FloatArray
    dist_coeffs: FloatArray = field(default_factory=lambda: np.zeros(5))


@dataclass(frozen=True)
class CameraFrame:
    """One wrist camera image.

    Attributes:
        image_rgb: shape (H, W, 3), uint8.
        intrinsics: the camera's intrinsics.
        time_s: backend time at which the image was exposed, s.
    """

    image_rgb: NDArray[np.uint8]
    intrinsics: CameraIntrinsics
    time_s: float


class Robot(ABC):
    """A UR-class arm with a wrist F/T sensor and a wrist camera.

    Implementations: the PyBullet charging cell (``hardware.sim``), the kinematic mock
    (``hardware.mock``) and, later, the URScript driver. None of them blocks in a motion command.
    """

    @property
    @abstractmethod
    def limits(self) -> SafetyLimits:
        """The safety limits this robot enforces."""

    @property
    @abstractmethod
    def tcp2flange(self) -> FloatArray:
        """The configured TCP offset (like UR's ``set_tcp``): the TCP in the flange frame,
        shape (4, 4), metres. ``flange2base = tcp2base @ inv(tcp2flange)``."""

    @abstractmethod
    def state(self) -> RobotState:
        """Latest state. Non-blocking."""

    @abstractmethod
    def move_linear(
        self,
        tcp2base: FloatArray,
        speed_mps: float,
        accel_mps2: float,
        stop_on_force_n: float | None = None,
    ) -> None:
        """Start a straight-line TCP move to ``tcp2base`` (shape (4, 4), metres) with a
        trapezoidal speed profile; orientation is interpolated by slerp.

        ``stop_on_force_n``: if given, the move ends as STOPPED as soon as the measured |F|
        exceeds it (a guarded move, checked at the backend's fastest rate).
        Non-blocking. Raises LimitViolation (nothing moves) when the target lies outside the
        workspace or the speed/acceleration exceed the limits.
        """

    @abstractmethod
    def move_joints(self, q_rad: FloatArray, speed_radps: float, accel_radps2: float) -> None:
        """Start a joint-space move to ``q_rad`` (shape (6,), rad). Non-blocking.
        Raises LimitViolation when the speed exceeds the limit or the final TCP pose lies
        outside the workspace."""

    @abstractmethod
    def move_velocity(
        self, twist_base: FloatArray, accel_mps2: float, stop_on_force_n: float | None = None
    ) -> None:
        """Start a Cartesian velocity motion ``[vx, vy, vz, wx, wy, wz]`` in ``base`` (m/s,
        rad/s), held until the next command or ``stop()``. The robot stops by itself (as a
        protective stop) if the TCP would leave the workspace. Non-blocking."""

    @abstractmethod
    def stop(self, decel_mps2: float | None = None) -> None:
        """Decelerate to standstill and hold (status becomes STOPPED). Idempotent,
        non-blocking; ``None`` means the backend's maximum deceleration."""

    @abstractmethod
    def zero_ft(self) -> None:
        """Tare the F/T sensor: the current reading becomes zero. Non-blocking."""

    @abstractmethod
    def reset_protective_stop(self) -> None:
        """Clear a latched protective stop so new commands are accepted. Non-blocking."""

    @property
    @abstractmethod
    def intrinsics(self) -> CameraIntrinsics:
        """The wrist camera's intrinsics."""

    @abstractmethod
    def capture(self) -> CameraFrame:
        """Return a wrist camera frame of the scene as it is now (``time_s``: when it was
        exposed). Blocks: in simulation while it renders (costs wall time, no simulated time;
        100-200 ms, in a render process on wall-clock runs), on a real robot for at most one
        frame period. A control loop on the wall clock must not call it from a tick: robots
        that offer :class:`hardware.capabilities.FrameRequests` take the exposure now and
        deliver the frame later (``request_frame()``); otherwise call it from a worker thread."""
