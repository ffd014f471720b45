"""What validates must be executable (issue 8, class 3).

Every number that reaches a motion is finite and inside the limits at load time; a command the
robot refuses at run time is a failure of that state that the mission cannot step over; YAML
1.2 numbers are numbers on the command line as in files; tags are refused everywhere.
"""

from __future__ import annotations

import numpy as np
import pytest

from executive.errors import MissionError
from executive.load import load_mission, load_mission_text
from executive.registry import load_backends, load_skills
from executive.runner import Runner
from tests.executive.helpers import REPO

MOCK = REPO / "missions" / "mock_demo.yaml"


def _load(path=MOCK, overrides=()):  # noqa: ANN001, ANN202 - test helper
    return load_mission(path, load_skills(), load_backends(), list(overrides))


@pytest.mark.parametrize("override, expected", [
    ("approach.params.position_m=[.nan, 0.15, 0.5]", "params.position_m[0]: expected a finite number"),
    ("approach.params.position_m=[0.5, .inf, 0.5]", "params.position_m[1]: expected a finite number"),
    ("approach.params.speed_mps=.nan", "params.speed_mps: expected a finite number"),
    ("approach.params.position_m=[1.5, 0.15, 0.5]",
     "params.position_m[0]: expected x inside limits.workspace_m [-0.8, 0.8] m, found 1.5 m"),
    ("approach.params.position_m=[0.5, 0.15, -0.2]",
     "params.position_m[2]: expected z inside limits.workspace_m [0, 0.9] m, found -0.2 m"),
    ("limits.max_force_n=.nan", "limits.max_force_n: expected a finite number"),
])
def test_non_finite_or_unreachable_targets_are_refused_at_load(override: str, expected: str):
    with pytest.raises(MissionError) as info:
        _load(overrides=[override])
    assert expected in str(info.value)
    assert f"--set {override}" in str(info.value)  # located at the argument that set it


def test_a_joint_target_out_of_range_is_refused_at_load():
    text = """
name: j
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    go: {skill: move_joints, params: {q_rad: [0, -1.57, 4.0, 0, 0, 0]}, on: {succeeded: succeeded}}
"""
    with pytest.raises(MissionError) as info:
        load_mission_text(text, "j.yaml", load_skills(), load_backends())
    assert "j.yaml:8:57: state 'go' (skill 'move_joints'): params.q_rad[2]: expected a joint angle in " \
           "[-3.1416, 3.1416] rad, found 4" in str(info.value)


def test_yaml_12_numbers_are_numbers_in_set_as_in_files():
    m = _load(overrides=["limits.max_force_n=5e1", "approach.params.speed_mps=1e-1"])
    assert m.spec.limits.max_force_n == 50.0 and m.root.children["approach"].params.speed_mps == 0.1
    with pytest.raises(MissionError) as info:  # YAML 1.1 octal and sexagesimal are not numbers
        _load(overrides=["limits.max_force_n=1:20"])
    assert "limits.max_force_n: expected a number (N), found '1:20'" in str(info.value)


@pytest.mark.parametrize("value", ["!!set {a, b}", "!!python/object/apply:os.system [ls]", "!!omap [a: 1]",
                                   "!!python/name:os.system"])
def test_tags_are_refused_on_scalars_mappings_and_sequences(value: str):
    with pytest.raises(MissionError) as info:
        _load(overrides=[f"blackboard.x={value}"])
    assert "tag" in str(info.value) and f"--set blackboard.x={value}" in str(info.value)


REFUSED = """
name: refused
version: 1
robot: {backend: mock}
blackboard:
  target: [[1, 0, 0, 2.5], [0, 1, 0, 0.1], [0, 0, 1, 0.5], [0, 0, 0, 1]]
root:
  outcomes: [succeeded, failed]
  states:
    go: {skill: move_to_pose, params: {pose_key: target}, on: {succeeded: after, failed: after}}
    after: {skill: wait, params: {duration_s: 0.1}, on: {succeeded: succeeded}}
"""


def test_a_refused_command_fails_its_state_and_the_run_even_if_the_mission_steps_over_it():
    # the target comes from the blackboard (known only at run time) and lies 2.5 m out: the
    # hardware refuses the move, the state fails, and although the mission routes 'failed' on to
    # a state that succeeds, the run is failed, naming the state and the refusal
    mission = load_mission_text(REFUSED, "refused.yaml", load_skills(), load_backends())
    backend = load_backends().get("mock")().create(mission.backend_settings, mission.spec.limits, 0)
    q0 = backend.robot.state().q_rad.copy()
    result = Runner(mission, backend).run()
    assert result.outcome == "succeeded" and result.exit_code == 1
    assert result.failed_state == "go"
    assert "outside the workspace" in result.failure
    assert np.allclose(backend.robot.state().q_rad, q0)  # nothing moved
