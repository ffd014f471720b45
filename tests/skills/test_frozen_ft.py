"""``FrozenFtCheck``: a live reading repeated between sensor updates is not frozen; a reading
bit-identical for ``frozen_s`` while the TCP moves is, unless it is an exact (noiseless) zero."""

from __future__ import annotations

import numpy as np

from hardware.interface import MotionStatus, RobotState
from skills.common import FrozenFtCheck


def _state(t: float, wrench: np.ndarray, speed_mps: float) -> RobotState:
    return RobotState(time_s=t, q_rad=np.zeros(6), qd_radps=np.zeros(6), tcp2base=np.eye(4),
                      tcp_twist_base=np.array([0.0, 0.0, speed_mps, 0, 0, 0]), wrench_tcp=wrench,
                      motion=MotionStatus.MOVING)


def _first_trip(readings: list[np.ndarray], speed_mps: float, tick_s: float = 0.002,
                per_reading: int = 4) -> float | None:
    check = FrozenFtCheck(0.1)
    for i in range(len(readings) * per_reading):  # 500 Hz ticks over a 125 Hz sensor
        t = i * tick_s
        if check.update(_state(t, readings[i // per_reading], speed_mps)):
            return t
    return None


def test_a_live_sensor_slower_than_the_ticks_is_not_frozen():
    rng = np.random.default_rng(0)
    assert _first_trip([rng.normal(0, 0.15, 6) for _ in range(200)], 0.02) is None


def test_a_frozen_reading_while_moving_is_caught_after_frozen_s():
    rng = np.random.default_rng(1)
    live = [rng.normal(0, 0.15, 6) for _ in range(50)]
    t = _first_trip(live + [live[-1]] * 100, 0.02)
    assert t is not None and 0.392 + 0.1 <= t <= 0.392 + 0.11  # the last live reading came at 0.392 s
    check = FrozenFtCheck(0.1)
    reason = None
    for i in range(100):
        reason = reason or check.update(_state(i * 0.002, live[0], 0.05))
    assert reason and reason.startswith("F/T sensor frozen") and "mm" in reason


def test_standing_still_or_a_noiseless_zero_is_not_frozen():
    w = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    assert _first_trip([w] * 100, 0.0) is None  # not moving
    assert _first_trip([np.zeros(6)] * 100, 0.05) is None  # the mock without noise
