"""How runs end when things go wrong (issue 8, classes 4 and 5): time budgets, a failure
followed by Ctrl-C, a protective stop while pressed against something, a robot that cannot be
made safe. In-process runs on the mock robot."""

from __future__ import annotations

from typing import Any

import numpy as np

from executive.load import load_mission_text
from executive.observers.base import Observer
from executive.registry import load_backends, load_skills
from executive.runner import DEFAULT_TIME_BUDGET_S, Runner
from tests.executive.conftest import mission_text
from tests.executive.stubs import StubBackend, stub_registry

WALL = "settings: {mock: {wall: {point_m: [0.55, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], stiffness_npm: 20000}}}"


def _mock_run(text: str, **kwargs: Any) -> tuple[Runner, Any]:
    mission = load_mission_text(text, "m.yaml", load_skills(), load_backends())
    backend = load_backends().get("mock")().create(mission.backend_settings, mission.spec.limits, 0)
    return Runner(mission, backend, **kwargs), backend


def test_a_cycle_that_takes_time_ends_when_the_root_timeout_runs_out_through_the_recovery_path():
    text = mission_text("""
        tick: {skill: count, params: {n: 5}, on: {succeeded: tock, preempted: safe}}
        tock: {skill: count, params: {n: 5}, on: {succeeded: tick, preempted: safe}}
        safe: {skill: count, on: {succeeded: failed}}
    """, outcomes="[failed]").replace("root:\n", "root:\n  timeout_s: 2.0\n")
    r = Runner(load_mission_text(text, "t.yaml", stub_registry()), StubBackend())
    result = r.run(max_ticks=10_000)
    assert result.exit_code == 1 and result.visits[-1].state == "safe"
    assert result.failed_state in ("tick", "tock") and "time budget of 2 s ran out" in result.failure
    assert 2.0 <= result.sim_time_s < 2.2


def test_every_run_has_a_default_time_budget():
    r = Runner(load_mission_text(mission_text("a: {skill: count, on: {succeeded: succeeded}}"), "t.yaml",
                                 stub_registry()), StubBackend())
    assert r.time_budget_s == DEFAULT_TIME_BUDGET_S == 3600.0


def test_ctrl_c_during_the_recovery_keeps_the_failure_and_exit_code_1():
    text = mission_text("""
        work: {skill: count, params: {n: 2, fail_attempts: 1}, on: {succeeded: succeeded, failed: recover}}
        recover: {skill: count, params: {n: 50}, on: {succeeded: failed, preempted: abort}}
        abort: {skill: count, on: {succeeded: preempted}}
    """)
    mission = load_mission_text(text, "t.yaml", stub_registry())
    r = Runner(mission, StubBackend())
    r.start()
    while r.active_states() != ("recover",):
        r.step()
    r.step(3)
    r.preempt()                                   # Ctrl-C while the failure is being handled
    result = r.run()
    assert result.exit_code == 1 and result.preempted
    assert result.failed_state == "work"          # the original failure, not the abort


def test_ctrl_c_while_the_mission_can_still_succeed_is_exit_3():
    text = mission_text("""
        work: {skill: count, params: {n: 50}, on: {succeeded: succeeded, preempted: abort}}
        abort: {skill: count, on: {succeeded: preempted}}
    """)
    r = Runner(load_mission_text(text, "t.yaml", stub_registry()), StubBackend())
    r.step(5)
    r.preempt()
    assert r.run().exit_code == 3


PRESSED = f"""
name: pressed
version: 1
robot: {{backend: mock, {WALL}}}
limits: {{max_force_n: 30}}
root:
  outcomes: [succeeded, failed]
  states:
    start: {{skill: move_to_pose, params: {{position_m: [0.50, 0.15, 0.50], speed_mps: 0.1}}, on: {{succeeded: press}}}}
    press:
      skill: move_relative
      params: {{offset_m: [0.1, 0, 0], frame: base, speed_mps: 0.05}}
      on: {{succeeded: failed, contact: failed, failed: back_off}}
    back_off:
      skill: move_relative
      params: {{offset_m: [-0.05, 0, 0], frame: base}}
      on: {{succeeded: succeeded, contact: failed, failed: failed}}
"""


def test_a_protective_stop_while_pressed_is_released_at_the_end_and_the_recording_says_how():
    # the unguarded press trips the 30 N protective stop against the wall; back_off cannot move
    # while the stop is latched; the run's ending unlocks it and backs the tool off the wall
    r, backend = _mock_run(PRESSED)
    logs: list[str] = []

    class Logs(Observer):
        inline = True

        def on_log(self, level: str, text: str, state: str, tick: int, time_s: float) -> None:
            logs.append(text)

    r.bus = type(r.bus)([Logs()])
    result = r.run()
    assert result.exit_code == 1 and result.failed_state == "back_off"
    assert "protective stop" in result.failure
    state = backend.robot.state()
    assert not state.protective_stop and np.linalg.norm(state.wrench_tcp[:3]) < 6.0
    assert "unlocked the protective stop" in result.summary["make_safe"] and "backed off" in result.summary["make_safe"]
    assert any("backed off" in line for line in logs)


class _Unsafe(StubBackend):
    def make_safe(self, timeout_s: float) -> tuple[bool, str]:
        return False, "|F| is still 416.0 N (above 30.0 N) after backing off 20.0 mm"


def test_a_robot_that_cannot_be_made_safe_is_a_hardware_fault():
    text = mission_text("a: {skill: choose, params: {outcome: other}, on: {succeeded: succeeded, other: failed}}")
    result = Runner(load_mission_text(text, "t.yaml", stub_registry()), _Unsafe()).run()
    assert result.exit_code == 4
    assert result.failure.startswith("could not make the robot safe: |F| is still 416.0 N")
