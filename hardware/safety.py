"""Leaving the robot safe at the end of a run, whatever the mission did.

:func:`release_contact` is the last step of every run's ending (the backend's ``make_safe``):
a latched protective stop is unlocked, and a tool still pressed against something is backed
off along the measured force, slowly, until the force is gone; then the robot is stopped. If
that cannot be done (the stop will not clear, the force stays, the time runs out) it says why,
and the run ends as a hardware fault: the robot could not be made safe.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hardware.interface import MotionStatus, Robot, RobotState

RELEASE_SPEED_MPS = 0.005
"""How fast the tool backs off a contact, m/s."""
RELEASE_ACCEL_MPS2 = 0.1
"""Acceleration of the back-off, m/s^2."""
MAX_RELEASE_M = 0.02
"""Farthest the tool backs off, m."""


def pressing_threshold_n(max_force_n: float) -> float:
    """|F| above which the tool counts as pressed against something at the end of a run: a
    fifth of the protective-stop limit, at least 5 N."""
    return max(5.0, 0.2 * max_force_n)


def release_contact(robot: Robot, step: Callable[[float], None], *, dt_s: float, timeout_s: float,
                    max_travel_m: float = MAX_RELEASE_M) -> tuple[bool, str]:
    """Unlock a protective stop and back off a contact force; stop the robot.

    Args:
        robot: the robot to make safe.
        step: advances the backend by ``dt_s`` seconds (steps the simulation, or waits for
            the next state of a real robot). Called in a loop: this function blocks.
        dt_s: control period, s. timeout_s: the longest this may take, s of backend time.
        max_travel_m: the farthest to back off, m.

    Returns:
        ``(safe, what_was_done)``; ``what_was_done`` is ``""`` when nothing was needed.
    """
    threshold = pressing_threshold_n(robot.limits.max_force_n)
    state = robot.state()
    if state.fault:
        return False, f"hardware fault: {state.fault}"
    force = float(np.linalg.norm(state.wrench_tcp[:3]))
    latched = state.protective_stop
    if not latched and force <= threshold:
        if state.motion is MotionStatus.MOVING:
            robot.stop()
        return True, ""
    done: list[str] = []
    if latched:
        robot.reset_protective_stop()
        if robot.state().protective_stop:
            return False, f"the protective stop ({state.stop_reason or 'latched'}) could not be unlocked"
        done.append(f"unlocked the protective stop ({state.stop_reason or 'latched'})")
    if force > threshold:
        backed, force = _back_off(robot, step, dt_s, timeout_s, max_travel_m, threshold)
        if force > threshold:
            return False, "; ".join(done + [f"|F| is still {force:.1f} N (above {threshold:.1f} N) after backing "
                                             f"off {backed * 1000:.1f} mm"])
        done.append(f"backed off {backed * 1000:.1f} mm from a {state_force(state):.1f} N contact "
                    f"(|F| now {force:.1f} N)")
    return True, "; ".join(done)


def state_force(state: RobotState) -> float:
    """|F| of a robot state, N."""
    return float(np.linalg.norm(state.wrench_tcp[:3]))


def _back_off(robot: Robot, step: Callable[[float], None], dt_s: float, timeout_s: float,
              max_travel_m: float, threshold: float) -> tuple[float, float]:
    """Move along the measured force until |F| < threshold; returns (travel m, final |F| N)."""
    state = robot.state()
    start = state.tcp2base[:3, 3].copy()
    force_base = state.tcp2base[:3, :3] @ state.wrench_tcp[:3]  # the environment pushes the tool this way
    direction = force_base / max(float(np.linalg.norm(force_base)), 1e-9)
    speed = min(RELEASE_SPEED_MPS, robot.limits.max_tcp_speed_mps)
    accel = min(RELEASE_ACCEL_MPS2, robot.limits.max_tcp_accel_mps2)
    robot.move_velocity(np.concatenate([direction * speed, np.zeros(3)]), accel)
    t = 0.0
    force = state_force(state)
    travel = 0.0
    while t < timeout_s:
        step(dt_s)
        t += dt_s
        state = robot.state()
        force = state_force(state)
        travel = float(np.linalg.norm(state.tcp2base[:3, 3] - start))
        if force < 0.5 * threshold or travel >= max_travel_m or state.protective_stop:
            break
    robot.stop()
    for _ in range(int(0.5 / dt_s)):  # let the stop settle
        step(dt_s)
        if robot.state().motion is not MotionStatus.MOVING:
            break
    return travel, state_force(robot.state())
