"""Helpers shared by the built-in skills."""

from __future__ import annotations

from typing import Any

from executive.skill import FAILED, Done
from hardware.interface import MotionStatus, RobotState

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]


def motion_done(state: RobotState, what: str = "motion") -> Done | None:
    """The outcome of a motion from the robot's status, or None while it moves.

    DONE -> ``succeeded``; a protective stop or an unexpected stop -> ``failed`` with the reason.
    """
    status = state.motion
    if status is MotionStatus.DONE:
        return Done("succeeded")
    if status is MotionStatus.PROTECTIVE_STOP:
        why = state.stop_reason or f"|F| {force_norm(state):.1f} N"
        return Done(FAILED, f"{what}: protective stop ({why})")
    if status is MotionStatus.STOPPED:
        why = f" ({state.stop_reason})" if state.stop_reason else ""
        return Done(FAILED, f"{what}: stopped before reaching its target{why}")
    if state.fault:
        return Done(FAILED, f"{what}: hardware fault: {state.fault}")
    return None


def force_norm(state: RobotState) -> float:
    """|F| of the measured wrench, N."""
    f = state.wrench_tcp[:3]
    return float((f[0] ** 2 + f[1] ** 2 + f[2] ** 2) ** 0.5)


def stop_if_moving(robot: Any) -> None:
    """Stop the robot if a motion is running (idempotent)."""
    if robot.state().motion is MotionStatus.MOVING:
        robot.stop()
