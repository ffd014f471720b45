"""Streaming a pose target to the robot through velocity commands (UR ``speedl`` style).

Every control tick :meth:`PoseServo.command` sends ``twist = feed_forward + gain * error``
(position error in m, orientation error as a rotation vector, both in ``base``), clipped to the
servo's speed limits, with ``Robot.move_velocity``. The robot's motion engine validates each
command against the safety limits and holds the twist until the next one, so a skill that stops
calling it must call ``robot.stop()``. Non-blocking.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hardware.interface import Robot
from skills.pih.frames import rotvec_between

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ServoGains:
    """``position_gain``, ``rotation_gain``: 1/s; speeds: the largest commanded; ``accel_mps2``:
    how fast the commanded twist may change (the engine ramps to it)."""

    position_gain: float = 10.0
    rotation_gain: float = 10.0
    max_speed_mps: float = 0.1
    max_angular_speed_radps: float = 0.6
    accel_mps2: float = 1.0


class PoseServo:
    """Drives the TCP toward a target pose, one velocity command per tick."""

    def __init__(self, gains: ServoGains | None = None) -> None:
        self.gains = gains or ServoGains()
        self.last_error_m = 0.0
        self.last_error_rad = 0.0

    def twist(self, measured: FloatArray, target: FloatArray, feed_forward: FloatArray | None = None) -> FloatArray:
        """The twist (6,) in ``base`` toward ``target`` (4, 4) from ``measured`` (4, 4)."""
        g = self.gains
        dp = target[:3, 3] - measured[:3, 3]
        dr = rotvec_between(measured[:3, :3], target[:3, :3])
        self.last_error_m = float(np.linalg.norm(dp))
        self.last_error_rad = float(np.linalg.norm(dr))
        out = np.concatenate([g.position_gain * dp, g.rotation_gain * dr])
        if feed_forward is not None:
            out += feed_forward
        v, w = float(np.linalg.norm(out[:3])), float(np.linalg.norm(out[3:]))
        if v > g.max_speed_mps:
            out[:3] *= g.max_speed_mps / v
        if w > g.max_angular_speed_radps:
            out[3:] *= g.max_angular_speed_radps / w
        return out

    def command(self, robot: Robot, target: FloatArray, feed_forward: FloatArray | None = None) -> FloatArray:
        """Send one velocity command toward ``target``; returns the twist sent. Raises the
        robot's LimitViolation if the twist breaks a limit."""
        out = self.twist(robot.state().tcp2base, target, feed_forward)
        robot.move_velocity(out, self.gains.accel_mps2)
        return out
