"""Mission loading: every malformed file gives exactly the expected messages; overrides;
random documents never crash the loader."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from executive.errors import MissionError
from executive.load import load_mission, load_mission_text
from executive.registry import Registry
from skills import basic, motion
from skills.backends.mock import MockBackendFactory, MockSettings

MALFORMED = sorted((Path(__file__).parent / "malformed").glob("*.yaml"))


def fixed_registries() -> tuple[Registry[Any], Registry[Any]]:
    """A fixed set of skills and backends, so messages that list them stay stable."""
    skills: Registry[Any] = Registry("chargehand.skills")
    for cls in (basic.Wait, basic.Hold, basic.ForceWatchdog, motion.MoveJoints, motion.MoveToPose,
                motion.MoveRelative):
        skills.add(cls.name, cls)
    backends: Registry[Any] = Registry("chargehand.backends")
    backends.add("mock", MockBackendFactory)
    return skills, backends


def test_there_are_at_least_twenty_malformed_missions():
    assert len(MALFORMED) >= 20


@pytest.mark.parametrize("path", MALFORMED, ids=[p.stem for p in MALFORMED])
def test_malformed_mission_gives_exact_messages(path: Path):
    expected = [line.removeprefix("# expect: ").replace("{file}", str(path))
                for line in path.read_text().splitlines() if line.startswith("# expect: ")]
    assert expected, f"{path.name} declares no '# expect:' lines"
    with pytest.raises(MissionError) as info:
        load_mission(path, *fixed_registries())
    assert [str(d) for d in info.value.diagnostics] == expected


GOOD = """
name: good
version: 1
robot: {backend: mock, settings: {mock: {force_noise_n: 0.1}}}
limits: {max_force_n: 80}
root:
  outcomes: [succeeded, failed]
  states:
    approach: {skill: move_relative, params: {offset_m: [0, 0, 0.05], speed_mps: 0.05}, on: {succeeded: pause, contact: failed}}
    pause: {skill: wait, params: {duration_s: 0.5}}
"""


def test_a_good_mission_loads_with_typed_params_and_settings():
    m = load_mission_text(GOOD, "good.yaml", *fixed_registries())
    node = m.root.children["approach"]
    assert node.params.offset_m == (0.0, 0.0, 0.05) and node.params.speed_mps == 0.05
    assert isinstance(m.backend_settings, MockSettings) and m.backend_settings.force_noise_n == 0.1
    assert m.spec.limits.max_force_n == 80.0
    routes = m.routes[node]
    assert routes["succeeded"].kind == "sibling" and routes["succeeded"].to == "pause"
    # 'failed' is not wired: it goes to the root's outcome of the same name
    assert routes["failed"].kind == "parent" and routes["failed"].to == "failed"


def test_overrides_are_validated_like_the_file():
    skills, backends = fixed_registries()
    m = load_mission_text(GOOD, "good.yaml", skills, backends,
                          overrides=["approach.params.speed_mps=0.02", "limits.max_force_n=60",
                                     "robot.settings.mock.force_noise_n=0"])
    assert m.root.children["approach"].params.speed_mps == 0.02
    assert m.spec.limits.max_force_n == 60 and m.backend_settings.force_noise_n == 0


def test_override_messages_name_the_argument():
    skills, backends = fixed_registries()
    with pytest.raises(MissionError) as info:
        load_mission_text(GOOD, "good.yaml", skills, backends, overrides=["approach.params.speed_mps=fast"])
    (diag,) = info.value.diagnostics
    assert str(diag) == ("--set approach.params.speed_mps=fast: state 'approach' (skill 'move_relative'): "
                         "params.speed_mps: expected a number (m/s), found 'fast'")
    with pytest.raises(MissionError) as info:
        load_mission_text(GOOD, "good.yaml", skills, backends, overrides=["nosuch.params.x=1", "limits"])
    assert sorted(str(d) for d in info.value.diagnostics) == [
        "--set limits: expected key.path=value, found no '='",
        "--set nosuch.params.x=1: 'nosuch' is neither a top-level section (name, version, description, "
        "robot, limits, blackboard, root) nor a state of the root (states: approach, pause)",
    ]


def test_merge_keys_let_states_share_a_definition():
    text = GOOD.replace("root:\n", "x-pause: &pause {skill: wait, params: {duration_s: 0.5}}\nroot:\n").replace(
        "    pause: {skill: wait, params: {duration_s: 0.5}}", "    pause:\n      <<: *pause\n      params: {duration_s: 0.2}")
    m = load_mission_text(text, "good.yaml", *fixed_registries())
    assert m.root.children["pause"].params.duration_s == 0.2   # the state's own key wins


def test_override_values_follow_the_file_yaml_rules():
    m = load_mission_text(GOOD, "good.yaml", *fixed_registries(), overrides=["description=yes"])
    assert m.spec.description == "yes"                            # YAML 1.2: not a boolean
    with pytest.raises(MissionError, match="alias that contains itself"):
        load_mission_text(GOOD, "good.yaml", *fixed_registries(), overrides=["blackboard.x=&a [*a]"])


def test_yaml_12_booleans_keep_on_and_yes_as_text():
    text = GOOD.replace("pause: {skill: wait, params: {duration_s: 0.5}}",
                        "pause: {skill: wait, params: {duration_s: 0.5}, description: yes}")
    m = load_mission_text(text, "good.yaml", *fixed_registries())
    assert m.root.children["pause"].spec.description == "yes"
    assert m.root.children["approach"].spec.on == {"succeeded": "pause", "contact": "failed"}


# -- property: random documents load or raise MissionError, nothing else --------------------

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10, 10), st.floats(allow_nan=True),
                    st.text(max_size=8), st.sampled_from(["wait", "move_relative", "succeeded", "failed",
                                                          "on", "states", "skill"]))
keys = st.sampled_from(["name", "version", "root", "states", "skill", "params", "on", "outcomes",
                        "parallel", "retry", "timeout_s", "limits", "robot", "blackboard", "a", "b",
                        "duration_s", "max_attempts", "backend", "done_when", "initial"])
documents = st.recursive(scalars, lambda children: st.one_of(
    st.lists(children, max_size=4), st.dictionaries(keys, children, max_size=5)), max_leaves=25)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=documents)
def test_random_documents_load_or_raise_mission_error(doc):
    text = yaml.safe_dump(doc)
    try:
        load_mission_text(text, "random.yaml", *fixed_registries())
    except MissionError as exc:
        assert exc.diagnostics and all(d.file == "random.yaml" for d in exc.diagnostics)


@settings(max_examples=200, deadline=None)
@given(text=st.text(alphabet=st.sampled_from(list("ab:{}[]-, \n'\"&*!|>%@`#0.")), max_size=60))
def test_random_text_loads_or_raises_mission_error(text):
    try:
        load_mission_text(text, "random.yaml", *fixed_registries())
    except MissionError:
        pass


@settings(max_examples=150, deadline=None)
@given(doc=st.dictionaries(st.sampled_from(["a", "b", "c"]), st.fixed_dictionaries(
    {"skill": st.sampled_from(["wait", "hold", "nope"]),
     "on": st.dictionaries(st.sampled_from(["succeeded", "failed", "force_limit", "x"]),
                           st.sampled_from(["a", "b", "c", "succeeded", "failed", "zz"]), max_size=3)}),
    min_size=1, max_size=3))
def test_random_state_graphs_load_or_raise_mission_error(doc):
    mission = {"name": "g", "version": 1, "robot": {"backend": "mock"},
               "root": {"outcomes": ["succeeded", "failed"], "states": doc}}
    try:
        load_mission_text(yaml.safe_dump(mission), "graph.yaml", *fixed_registries())
    except MissionError as exc:
        assert exc.diagnostics
