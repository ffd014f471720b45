"""Where the deadline misses go (executive/cycle.py) and how a paced loop is scheduled
(executive/scheduling.py). Cycle times are handed in, never measured: nothing here is timed."""

from __future__ import annotations

import os
import sys

import pytest

from executive.cycle import PARTS, CycleMeter
from executive.errors import RunError
from executive.scheduling import REALTIME_SWITCH_INTERVAL_S, checked_priority, paced_loop

MS = 1_000_000
PHYSICS, SKILLS = PARTS.index("physics"), PARTS.index("skills")


def test_a_missed_cycle_is_charged_to_its_biggest_part_and_to_the_active_states():
    states = ["open_cover/locate"]
    meter = CycleMeter(0.002, lambda: tuple(states))
    meter.begin(0)
    meter.add(PHYSICS, 3 * MS)                   # the simulated robot took the cycle
    meter.end(int(3.2 * MS))
    assert meter.missed
    states[0] = "insert/push"
    meter.begin(10 * MS)
    meter.add(SKILLS, MS // 2)                   # in time
    meter.end(10 * MS + MS)
    assert not meter.missed
    meter.begin(20 * MS, late_ns=5 * MS)         # woke 5 ms late, then a short cycle
    meter.end(20 * MS + MS // 4)
    s = meter.summary()
    assert s["deadline_misses"] == 2
    assert s["deadline_misses_by_part.physics"] == 1 and "deadline_misses_by_part.skills" not in s
    assert s["deadline_misses_late"] == 1
    assert s["deadline_misses_by_state.open_cover/locate"] == 1 and s["deadline_misses_by_state.insert/push"] == 1


def test_a_paced_loop_gets_the_short_switch_interval_and_gives_it_back():
    before = sys.getswitchinterval()
    with paced_loop(True, 0, []) as scheduling:
        assert scheduling == "normal"
        assert sys.getswitchinterval() == pytest.approx(REALTIME_SWITCH_INTERVAL_S)
    assert sys.getswitchinterval() == before
    with paced_loop(False, 20, []) as scheduling:  # as fast as possible: nothing changes
        assert scheduling == "normal" and sys.getswitchinterval() == before


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="Linux scheduling")
def test_a_real_time_priority_is_taken_or_reported_refused_and_always_undone():
    policy = os.sched_getscheduler(0)
    with paced_loop(True, 3, []) as scheduling:
        if scheduling == "SCHED_FIFO 3":
            assert os.sched_getscheduler(0) == os.SCHED_FIFO
        else:
            assert scheduling == "normal (SCHED_FIFO 3 refused)"
    assert os.sched_getscheduler(0) == policy
    with pytest.raises(RunError, match="expected 0 .* to 99, found 100"):
        checked_priority(100)


def test_a_paced_runs_preparations_are_neither_run_time_nor_the_first_ticks_lateness(make_runner):
    """Loading models, starting a render process (the backend's ``begin_run``) take seconds
    before the first tick; the run's time and its first deadline start after them."""
    import time

    from tests.executive.stubs import StubBackend

    class SlowStart(StubBackend):
        def begin_run(self, paced: bool) -> None:
            time.sleep(0.3)  # the preparations

    r = make_runner("""
        a: {skill: count, params: {n: 3}, on: {succeeded: succeeded}}
    """, backend=SlowStart(), paced=True)
    r.start()
    assert r.clock.now_s() < 0.3
    while r.step(late_s=r.clock.wait_next_tick()):
        pass
    assert r.result is not None and r.result.outcome == "succeeded"
    # without the restart the first tick would be 300 ms late (a loaded machine may still
    # wake a tick a few ms late: that is not what is tested)
    assert r.meter.summary()["deadline_worst_overrun_us"] < 200_000, r.meter.summary()
