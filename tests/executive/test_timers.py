"""Timeouts, retry attempts, deferred start failures, the chart hooks and the hard stop, each
without a runner (and the first without a statechart)."""

from __future__ import annotations

from typing import Any

from executive.activity import ActiveSkills, Visits
from executive.blackboard import Blackboard
from executive.chart_hooks import ChartHooks
from executive.compile import PREEMPT_EVENT, START_ERROR_EVENT, compile_mission
from executive.ending import RunClosing
from executive.load import load_mission_text
from executive.timers import Timers
from tests.executive import stubs
from tests.executive.conftest import mission_text

MISSION = """
    outer:
      states:
        a: {skill: count, params: {n: 3}, timeout_s: 1.0, retry: {max_attempts: 3, delay_s: 0.5}, on: {succeeded: done}}
      outcomes: [done, failed]
      timeout_s: 1.0
      on: {done: succeeded}
"""


def _mission() -> Any:
    return load_mission_text(mission_text(MISSION), "t.yaml", stubs.stub_registry())


def test_attempts_are_counted_per_entry_of_the_enclosing_state():
    mission = _mission()
    a = mission.root.children["outer"].children["a"]
    timers = Timers()
    timers.entered(a, 0.0, from_retry=False)
    assert timers.attempt(a) == 1 and timers.can_retry(a)
    timers.wait_entered(a, 0.2)                       # failed once: its retry wait counts attempt 2
    timers.entered(a, 0.7, from_retry=True)
    assert timers.attempt(a) == 2 and timers.can_retry(a)
    timers.wait_entered(a, 0.9)
    assert timers.attempt(a) == 3 and not timers.can_retry(a)   # max_attempts: 3
    timers.entered(a, 5.0, from_retry=False)          # the enclosing state entered afresh
    assert timers.attempt(a) == 1 and timers.can_retry(a)


def test_timeouts_and_waits_fall_due_once_and_lazily():
    mission = _mission()
    outer = mission.root.children["outer"]
    a = outer.children["a"]
    timers = Timers()
    timers.entered(outer, 0.0, from_retry=False)
    timers.entered(a, 0.0, from_retry=False)
    assert list(timers.due(0.99)) == []
    due = timers.due(1.0)
    first = next(due)
    assert first.kind == "timeout" and first.node is outer and first.reason == "timed out after 1 s"
    timers.exited(a)                                   # the parent's timeout exited the child
    assert list(due) == []                             # so the child's timeout is not reported
    assert list(timers.due(2.0)) == []                 # and nothing is reported twice
    timers.wait_entered(a, 3.0)
    assert list(timers.due(3.4)) == []
    assert [e.kind for e in timers.due(3.5)] == ["retry"]
    timers.wait_exited(a)
    assert list(timers.due(4.0)) == []


def test_a_failed_start_is_handed_over_at_the_next_tick_only():
    mission = _mission()
    a = mission.root.children["outer"].children["a"]
    timers = Timers()
    error = RuntimeError("boom")
    timers.defer_start_error(a, error)                 # during tick N
    pending = timers.take_start_errors()               # tick N+1 routes it ...
    timers.defer_start_error(a, error)                 # ... and the failure it leads to waits
    assert pending == [(a, error)]
    assert timers.take_start_errors() == [(a, error)]  # for tick N+2
    assert timers.take_start_errors() == []


def test_chart_hooks_start_and_stop_skills_and_name_how_states_ended():
    mission = _mission()
    skills = ActiveSkills(None, Blackboard(), mission.spec.limits, lambda: 0.0, lambda *a: None, lambda r: None)
    skills.instantiate(list(mission.root.leaves()))
    timers, visits = Timers(), Visits()
    hooks = ChartHooks(timers, skills, visits, lambda: 0.0, lambda node, exc: None)
    compiled = compile_mission(mission, hooks)
    hooks.compiled = compiled
    a = mission.root.children["outer"].children["a"]
    a_id = compiled.ids[a]
    hooks.entered(a_id)
    assert a in skills and stubs.JOURNAL == [("start", "outer/a")]
    for event, outcome in ((compiled.outcome_events[(a, "succeeded")], "succeeded"), (PREEMPT_EVENT, "preempted"),
                           (START_ERROR_EVENT, "failed"), ("something.else", "stopped")):
        hooks.event = event
        assert hooks.exit_outcome(a) == outcome
    hooks.event = compiled.outcome_events[(a, "succeeded")]
    hooks.exited(a_id)
    assert a not in skills and stubs.JOURNAL[-1] == ("stop", "outer/a")
    assert visits.done[-1].state == "outer/a" and visits.done[-1].outcome == "succeeded"
    wait_id = compiled.wait_ids[a]
    hooks.entered(wait_id)
    assert timers.attempt(a) == 2 and hooks.can_retry(a_id)
    hooks.event = compiled.wait_done_events[a]
    hooks.exited(wait_id)
    hooks.entered(a_id)                                # back from its wait: not a fresh entry
    assert timers.attempt(a) == 2


class _Backend:
    """Counts safe_stop calls and whether a motion was commanded after the last one."""

    def __init__(self) -> None:
        self.robot: Any = None
        self.calls: list[str] = []

    def safe_stop(self) -> None:
        self.calls.append("safe_stop")


class _MovesInStop:
    name = "moves_in_stop"

    def __init__(self, backend: _Backend) -> None:
        self.backend = backend

    def stop(self, ctx: Any) -> None:
        self.backend.calls.append("skill stop commands a motion")


def test_a_hard_stop_brakes_again_after_the_skills_stopped():
    # a skill's stop() may itself command a motion (a retract, a bug): the hard stop must end
    # with the robot braking whatever the skills did, hence safe_stop before and after
    backend = _Backend()

    class _Skills:
        def stop_all(self) -> list[Any]:
            _MovesInStop(backend).stop(None)
            return []

    RunClosing(backend, _Skills(), lambda *a: None).stop_everything()  # type: ignore[arg-type]
    assert backend.calls == ["safe_stop", "skill stop commands a motion", "safe_stop"]
