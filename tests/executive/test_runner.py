"""Hand-ticked runner tests on stub skills: after each step, assert what is active."""

from __future__ import annotations

import pytest

from executive.observers.base import Observer, TransitionInfo
from tests.executive import stubs
from tests.executive.stubs import JOURNAL, StubBackend


class Collect(Observer):
    inline = True  # called on the control thread, so each step's transitions are there at once

    def __init__(self) -> None:
        self.transitions: list[TransitionInfo] = []
        self.ended = 0

    def on_transition(self, transition: TransitionInfo) -> None:
        self.transitions.append(transition)

    def on_run_end(self, result: object) -> None:
        self.ended += 1


def test_sequence_ticks_one_skill_at_a_time(make_runner):
    r = make_runner("""
        a: {skill: count, params: {n: 2}, on: {succeeded: b}}
        b: {skill: count, params: {n: 1}, on: {succeeded: succeeded}}
    """)
    r.start()
    assert r.active_states() == ("a",)          # a started, not ticked yet
    assert r.step() and r.active_states() == ("a",)   # a: tick 1 -> RUNNING
    assert r.step() and r.active_states() == ("b",)   # a: tick 2 -> Done, b started same tick
    assert not r.step()                               # b: tick 1 -> Done -> root succeeded
    assert r.result.outcome == "succeeded" and r.result.exit_code == 0
    assert JOURNAL == [("start", "a"), ("tick", "a"), ("tick", "a"), ("stop", "a"), ("start", "b"),
                       ("tick", "b"), ("stop", "b")]
    assert [v.state for v in r.result.visits] == ["a", "b"]
    assert r.result.ticks == 2


def test_nested_compound_outcome_bubbles_up(make_runner):
    obs = Collect()
    r = make_runner("""
        outer:
          states:
            inner:
              states:
                x: {skill: choose, params: {outcome: other}, on: {succeeded: y, other: broke, failed: broke}}
                y: {skill: count, on: {failed: broke}}
              outcomes: [broke, succeeded]
              on: {succeeded: after}
            after: {skill: count, on: {failed: broke}}
          outcomes: [succeeded, broke]
          on: {broke: recover}
        recover: {skill: count, on: {succeeded: failed}}
    """, observers=[obs])
    # inner.broke -> outer passes 'broke' (no 'on' entry) to outer.broke -> recover -> failed
    result = r.run()
    assert result.outcome == "failed" and result.exit_code == 1
    assert [v.state for v in result.visits] == ["outer/inner/x", "recover"]
    assert [(t.source, t.target) for t in obs.transitions] == [
        ("", "outer/inner/x"), ("outer/inner/x", "outer/inner/broke"),
        ("outer/inner", "outer/broke"), ("outer", "recover"), ("recover", "failed")]
    assert obs.transitions[2].outcome == "broke"


def test_parallel_all_waits_for_every_region_and_uses_priority(make_runner):
    r = make_runner("""
        both:
          parallel:
            fast: {skill: choose, params: {n: 2, outcome: other}, on: {other: partial, succeeded: done, failed: partial}}
            slow: {skill: choose, params: {n: 5}, on: {succeeded: done, other: partial, failed: partial}}
          outcomes: [partial, done]
          on: {partial: failed, done: succeeded}
    """)
    r.start()
    assert r.active_states() == ("both/fast", "both/slow")
    r.step(2)
    assert r.active_states() == ("both/fast/partial", "both/slow")   # fast finished, slow runs on
    r.step(3)
    # both done: 'partial' comes first in the declared outcomes, so it wins
    assert r.finished and r.result.outcome == "failed"
    assert r.result.ticks == 4   # finished during the 5th tick, at t = 4 periods


def test_parallel_first_stops_the_other_region(make_runner):
    r = make_runner("""
        guarded:
          parallel:
            motion: {skill: count, params: {n: 3}, on: {succeeded: ok, failed: bad}}
            watchdog: {skill: forever, on: {succeeded: ok, failed: bad}}
          outcomes: [ok, bad]
          done_when: first
          on: {ok: succeeded, bad: failed}
    """)
    result = r.run()
    assert result.outcome == "succeeded" and result.ticks == 2
    assert ("stop", "guarded/watchdog") in JOURNAL
    assert {v.state: v.outcome for v in result.visits} == {"guarded/motion": "succeeded",
                                                            "guarded/watchdog": "stopped"}


def test_parallel_interrupt_on_failed_ends_at_once(make_runner):
    r = make_runner("""
        both:
          parallel:
            a: {skill: count, params: {n: 2, fail_attempts: 1}, on: {succeeded: done}}
            b: {skill: forever, on: {succeeded: done}}
          outcomes: [done, failed]
          on: {done: succeeded}
    """, outcomes="[succeeded, failed]")
    # both.failed (default interrupt_on: [failed]) bubbles to root.failed; done -> root? no: wire it
    result = r.run()
    assert result.outcome == "failed" and result.ticks == 1   # at once, b still running
    assert ("stop", "both/b") in JOURNAL
    assert result.failed_state == "both/a"
    assert "planned failure" in result.failure


def test_retry_runs_the_state_again_after_the_delay(make_runner):
    r = make_runner("""
        flaky:
          skill: count
          params: {n: 1, fail_attempts: 2}
          retry: {max_attempts: 3, delay_s: 0.04}
          on: {succeeded: succeeded}
    """, rate_hz=100)
    result = r.run()
    assert result.outcome == "succeeded"
    starts = [e for e in JOURNAL if e == ("start", "flaky")]
    assert len(starts) == 3
    states = [v.state for v in result.visits]
    assert states == ["flaky", "flaky (retry wait)", "flaky", "flaky (retry wait)", "flaky"]
    wait = result.visits[1]
    assert wait.end_s - wait.start_s == pytest.approx(0.04)


def test_retry_exhausted_takes_the_failure_route(make_runner):
    r = make_runner("""
        flaky:
          skill: count
          params: {fail_attempts: 5}
          retry: {max_attempts: 2}
          on: {succeeded: succeeded, failed: cleanup}
        cleanup: {skill: count, on: {succeeded: failed}}
    """)
    result = r.run()
    assert [v.state for v in result.visits] == ["flaky", "flaky (retry wait)", "flaky", "cleanup"]
    assert result.outcome == "failed" and result.failed_state == "flaky"


def test_timeout_stops_the_skill_and_routes_like_failed(make_runner):
    r = make_runner("""
        stuck: {skill: forever, timeout_s: 0.1, on: {succeeded: succeeded, failed: cleanup}}
        cleanup: {skill: count, on: {succeeded: failed}}
    """, rate_hz=100)
    result = r.run()
    assert result.outcome == "failed"
    assert JOURNAL[:2] == [("start", "stuck"), ("stop", "stuck")]
    assert result.visits[0].outcome == "timeout" and result.visits[0].end_s == pytest.approx(0.1)
    assert result.failed_state == "stuck" and "timed out after 0.1 s" in result.failure


def test_timeout_of_a_compound_state(make_runner):
    r = make_runner("""
        block:
          states:
            a: {skill: forever, on: {succeeded: done, failed: done}}
          outcomes: [done]
          timeout_s: 0.05
          on: {done: succeeded, timeout: late}
        late: {skill: count, on: {succeeded: failed}}
    """, rate_hz=100)
    result = r.run()
    assert [v.state for v in result.visits] == ["block/a", "late"]
    assert ("stop", "block/a") in JOURNAL


def test_preemption_goes_through_the_recovery_state(make_runner):
    obs = Collect()
    r = make_runner("""
        work: {skill: forever, on: {succeeded: succeeded, preempted: retract}}
        retract: {skill: count, params: {n: 3}, on: {succeeded: preempted}}
    """, observers=[obs])
    r.start()
    r.step(5)
    r.preempt()
    assert r.step()                      # preempt handled: work stopped, retract started
    assert r.active_states() == ("retract",)
    assert ("stop", "work") in JOURNAL
    r.preempt()                          # a second preempt request is not sent twice
    result = r.run()
    assert result.outcome == "preempted" and result.exit_code == 3 and result.preempted
    assert [t.event for t in obs.transitions][1] == "preempt"
    assert obs.ended == 1


def test_hard_stop_stops_the_robot_and_the_skills(make_runner):
    backend = StubBackend()
    r = make_runner("""
        work: {skill: forever, on: {succeeded: succeeded, preempted: retract}}
        retract: {skill: forever, on: {succeeded: preempted}}
    """, backend=backend)
    r.start()
    r.preempt()
    r.step()
    r.hard_stop()
    assert not r.step()
    assert r.result.exit_code == 3 and r.result.outcome == "preempted"
    assert ("stop", "retract") in JOURNAL and backend.safe_stops >= 1


def test_preempt_without_a_recovery_route_stops_hard(make_runner):
    backend = StubBackend()
    r = make_runner("""
        work: {skill: forever, on: {succeeded: succeeded, failed: succeeded}}
    """, outcomes="[succeeded]", backend=backend)
    r.start()
    r.preempt()
    assert not r.step()
    assert r.result.exit_code == 3 and "routes no recovery" in r.result.failure
    assert backend.safe_stops >= 1 and ("stop", "work") in JOURNAL


@pytest.mark.parametrize("where, text", [("start", "RuntimeError in start(): boom in start"),
                                          ("tick", "ValueError in tick(): boom in tick")])
def test_exception_in_a_skill_becomes_its_failed_outcome(make_runner, where, text):
    obs = Collect()
    r = make_runner(f"""
        risky: {{skill: boom, params: {{where: {where}}}, on: {{succeeded: succeeded, failed: cleanup}}}}
        cleanup: {{skill: count, on: {{succeeded: failed}}}}
    """, observers=[obs])
    result = r.run()
    assert result.outcome == "failed" and result.exit_code == 1
    assert result.failed_state == "risky" and text in result.failure
    step = next(t for t in obs.transitions if t.source == "risky")
    assert step.target == "cleanup" and text in step.reason
    assert JOURNAL.count(("stop", "risky")) == 1
    if where == "start":
        assert step.event == "error.execution"


def test_start_error_in_one_region_leaves_the_other_running(make_runner):
    r = make_runner("""
        both:
          parallel:
            a: {skill: boom, params: {where: start}, on: {succeeded: done, failed: broke}}
            b: {skill: count, params: {n: 3}, on: {succeeded: done, failed: broke}}
          outcomes: [broke, done]     # in 'all' mode the first listed outcome reached wins
          on: {done: succeeded, broke: failed}
    """)
    r.start()
    assert r.active_states() == ("both/a", "both/b")          # a's start() raised ...
    r.step()
    assert r.active_states() == ("both/a/broke", "both/b")    # ... routed at the next tick
    assert ("tick", "both/a") not in JOURNAL                   # a failed skill is never ticked
    result = r.run()
    assert result.outcome == "failed" and result.ticks == 2   # b ran its 3 ticks


def test_contract_violations_fail_the_state_with_the_reason(make_runner):
    r = make_runner("""
        bad: {skill: bad_return, on: {succeeded: succeeded}}
    """)
    result = r.run()
    assert result.outcome == "failed" and "expected RUNNING or Done" in result.failure
    r = make_runner("""
        peek: {skill: sneaky, on: {succeeded: succeeded}}
    """, extra="blackboard: {secret: 42}\n")
    result = r.run()
    assert "read blackboard key 'secret' that its skill does not declare" in result.failure


def test_blackboard_values_flow_between_states(make_runner):
    obs = Collect()
    r = make_runner("""
        write: {skill: count, params: {n: 4, key: x}, on: {succeeded: read}}
        read: {skill: reader, on: {succeeded: succeeded}}
    """, observers=[obs])
    result = r.run()
    assert result.outcome == "succeeded"
    assert obs.transitions[-1].reason == "read 4"


def test_pause_freezes_run_but_step_single_steps(make_runner):
    r = make_runner("""
        a: {skill: count, params: {n: 3}, on: {succeeded: succeeded}}
    """)
    r.start()
    r.pause()
    assert r.paused
    r.step()
    assert r.tick_count == 1 and not r.finished
    r.resume()
    assert r.run().outcome == "succeeded" and r.tick_count == 2


def test_hardware_fault_ends_with_exit_code_4(make_runner):
    backend = StubBackend(fault_at_tick=3)
    r = make_runner("""
        work: {skill: forever, on: {succeeded: succeeded}}
    """, backend=backend)
    result = r.run()
    assert result.exit_code == 4 and result.fault == "emergency stop pressed"
    assert backend.safe_stops >= 1 and ("stop", "work") in JOURNAL


def test_backend_exception_is_a_fault_not_a_crash(make_runner):
    class Exploding(StubBackend):
        def step(self, dt_s: float) -> None:
            raise OSError("socket closed")

    r = make_runner("""
        work: {skill: forever, on: {succeeded: succeeded}}
    """, backend=Exploding())
    result = r.run()
    assert result.exit_code == 4 and "OSError: socket closed" in result.fault


def test_rate_limit_is_enforced(make_runner):
    from executive.errors import RunError

    with pytest.raises(RunError, match=r"expected a rate in \(0, 500\] Hz, found 600"):
        make_runner("""
            a: {skill: count, on: {succeeded: succeeded}}
        """, rate_hz=600)


def test_same_mission_gives_the_same_transitions(make_runner):
    def trace() -> list[tuple[str, str, int]]:
        obs = Collect()
        r = make_runner("""
            a: {skill: count, params: {n: 7, fail_attempts: 1}, retry: {max_attempts: 2, delay_s: 0.1},
                on: {succeeded: b}}
            b: {skill: count, params: {n: 2}, on: {succeeded: succeeded}}
        """, observers=[obs])
        r.run()
        return [(t.source, t.target, t.tick) for t in obs.transitions]

    assert trace() == trace()
    assert stubs.JOURNAL  # the stubs really ran


def test_a_loop_of_failing_starts_stays_preemptible(make_runner):
    r = make_runner("""
        press: {skill: boom, params: {where: start}, on: {succeeded: succeeded, failed: back, preempted: safe}}
        back: {skill: boom, params: {where: start}, on: {succeeded: succeeded, failed: press, preempted: safe}}
        safe: {skill: count, on: {succeeded: preempted}}
    """)
    r.start()
    r.step(20)                       # one hop per tick: the loop never blocks the tick
    assert not r.finished
    r.preempt()
    result = r.run()
    assert result.exit_code == 3 and [v.state for v in result.visits][-1] == "safe"


def test_preempt_during_a_retry_wait_takes_the_preempt_route(make_runner):
    r = make_runner("""
        flaky:
          skill: count
          params: {fail_attempts: 5}
          retry: {max_attempts: 3, delay_s: 1.0}
          on: {succeeded: succeeded, preempted: safe}
        safe: {skill: count, on: {succeeded: preempted}}
    """)
    r.start()
    r.step(3)
    assert r.active_states() == ("flaky (retry wait)",)
    r.preempt()
    result = r.run()
    assert [v.state for v in result.visits][-1] == "safe" and result.exit_code == 3
    assert result.failed_state is None        # the planned failure is not the story of this run


def test_a_timeout_that_leads_nowhere_is_refused():
    from executive.errors import MissionError
    from executive.load import load_mission_text
    from tests.executive.conftest import mission_text
    from tests.executive.stubs import stub_registry

    text = mission_text("""
        seq:
          states:
            a: {skill: forever, on: {succeeded: done, failed: done}}
          outcomes: [done]
          timeout_s: 0.1
          on: {done: succeeded}
    """, outcomes="[succeeded]")
    with pytest.raises(MissionError, match="can time out but 'timeout' leads nowhere"):
        load_mission_text(text, "t.yaml", stub_registry())


def test_a_parallel_state_retries_after_a_timeout(make_runner):
    r = make_runner("""
        both:
          parallel:
            x: {skill: forever, on: {succeeded: ok, failed: ok}}
            y: {skill: forever, on: {succeeded: ok, failed: ok}}
          outcomes: [ok]
          timeout_s: 0.05
          retry: {max_attempts: 3}
          on: {ok: succeeded, timeout: failed}
    """, rate_hz=100)
    result = r.run()
    assert [v.state for v in result.visits].count("both/x") == 3 and result.outcome == "failed"


def test_attempts_start_again_when_the_enclosing_state_is_retried(make_runner):
    r = make_runner("""
        outer:
          states:
            a: {skill: count, params: {fail_attempts: 1}, retry: {max_attempts: 2}, on: {succeeded: b}}
            b: {skill: choose, params: {outcome: other}, on: {succeeded: done, other: failed}}
          outcomes: [done, failed]
          retry: {max_attempts: 2}
          on: {done: succeeded}
    """)
    result = r.run()
    # each outer attempt gives 'a' its own two attempts: fail, retry, succeed - twice
    assert [v.state for v in result.visits].count("outer/a") == 4


def test_max_ticks_stops_the_robot(make_runner):
    backend = StubBackend()
    r = make_runner("""
        work: {skill: forever, on: {succeeded: succeeded}}
    """, backend=backend)
    result = r.run(max_ticks=5)
    assert result.outcome == "aborted" and backend.safe_stops >= 1 and ("stop", "work") in JOURNAL


def test_wall_clock_skips_missed_ticks_after_a_stall():
    import time as _time

    from executive.clock import WallClock

    clock = WallClock(0.002)
    clock.wait_next_tick()
    _time.sleep(0.05)                       # a 25-period stall
    clock.advance()
    clock.wait_next_tick()                  # late: the schedule restarts here
    t0 = _time.monotonic()
    for _ in range(5):
        clock.advance()
        clock.wait_next_tick()
    assert _time.monotonic() - t0 >= 0.008  # 5 paced ticks, not a catch-up burst
    assert clock.now_s() >= 0.05            # the clock itself never jumps back
