"""Helpers shared by the built-in skills."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from functools import lru_cache
from typing import Any, TypeVar

from executive.skill import FAILED, Done, SkillContext
from hardware.interface import MotionStatus, RobotState

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]
T = TypeVar("T")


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


@lru_cache(maxsize=1)
def _perception_worker() -> ThreadPoolExecutor:
    """The one thread perception runs on during wall-clock runs (detectors are shared, cached
    objects: one thread at a time uses them)."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="chargehand-perception",
                              initializer=_below_the_loop)


def _below_the_loop() -> None:
    """The worker is started from the control loop's thread and inherits its scheduling: under
    ``--rt-priority`` (``SCHED_FIFO``), one priority below it, so the loop preempts the worker
    and the OS never preempts the worker while it holds the GIL the loop waits for."""
    import os

    if hasattr(os, "sched_setscheduler") and os.sched_getscheduler(0) == os.SCHED_FIFO:
        priority = os.sched_getparam(0).sched_priority
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(max(1, priority - 1)))


def perceive(ctx: SkillContext, fn: Callable[..., T], *args: Any) -> Future[T]:
    """Run perception work ``fn(*args)`` (waiting for a camera frame, a tag detection, a point
    cloud fit) where the run allows: on a wall-clock run (``ctx.realtime``) on the perception
    worker thread, so the tick returns at once and polls ``done()`` on later ticks (OpenCV and
    numpy release the GIL in their heavy calls); on an as-fast-as-possible run inside this call,
    so the future is done when it returns and the run stays deterministic. ``fn`` must not
    touch ``ctx`` (publish and write the blackboard from the tick, on the control thread)."""
    if ctx.realtime:
        return _perception_worker().submit(fn, *args)
    future: Future[T] = Future()
    try:
        future.set_result(fn(*args))
    except Exception as exc:  # re-raised by result() in the tick, as if raised there
        future.set_exception(exc)
    return future
