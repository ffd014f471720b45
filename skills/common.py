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


FT_FROZEN_S = 0.1
"""How long a live F/T reading may stay bit-identical while the TCP moves before it counts as
frozen, s (a live sensor's noise changes every reading: the cell's 0.15 N, a UR's at 125-500 Hz)."""
FT_MOVING_MPS = 0.002
"""TCP speed above which the F/T check watches, m/s."""


class FrozenFtCheck:
    """Detects a frozen F/T sensor in a guarded motion: the wrench bit-identical for
    ``frozen_s`` of backend time while the TCP moves. Create one in a skill's ``start``,
    call :meth:`update` every tick.

    A live sensor never repeats a reading exactly (its noise), so a repeat longer than a few
    sensor periods means the reading is stale. A noiseless backend (the mock without noise,
    an exact zero wrench) repeats legitimately: the check arms only once the reading has changed
    or is not exactly zero. Ticks faster than the sensor repeat a reading; ``frozen_s`` is
    several sensor periods long, so they do not count.

    Args:
        frozen_s: the longest repeat of a moving reading, s.
    """

    def __init__(self, frozen_s: float = FT_FROZEN_S) -> None:
        self.frozen_s = frozen_s
        self._last: tuple[float, ...] | None = None
        self._since_s = 0.0
        self._moved_m = 0.0
        self._prev_time_s: float | None = None
        self._samples = 0

    def update(self, state: RobotState) -> str | None:
        """The reason the sensor is frozen (naming the sensor, the time and the distance), or None."""
        w = tuple(float(v) for v in state.wrench_tcp)
        v = state.tcp_twist_base[:3]
        speed = float((v[0] ** 2 + v[1] ** 2 + v[2] ** 2) ** 0.5)
        dt = 0.0 if self._prev_time_s is None else max(0.0, state.time_s - self._prev_time_s)
        self._prev_time_s = state.time_s
        if w != self._last or speed < FT_MOVING_MPS:
            self._last, self._since_s, self._moved_m, self._samples = w, state.time_s, 0.0, 1
            return None
        self._moved_m += speed * dt
        self._samples += 1
        if not any(w):  # an exact zero: a noiseless backend, not a stale reading
            return None
        if state.time_s - self._since_s >= self.frozen_s:
            return (f"F/T sensor frozen: the wrench has not changed for {state.time_s - self._since_s:.2f} s "
                    f"({self._samples} readings) while the TCP moved {self._moved_m * 1000:.1f} mm; "
                    f"|F| = {force_norm(state):.1f} N is stale")
        return None
