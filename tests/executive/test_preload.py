"""``Skill.preload``: what a skill needs is loaded before the run starts, never in a control
cycle; a skill that cannot load it ends the run before anything moves, naming the state."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel

from executive.load import load_mission_text
from executive.runner import Runner
from tests.executive.conftest import mission_text
from tests.executive.stubs import JOURNAL, Count, StubBackend, stub_registry

LOADED: list[str] = []


class Preloading(Count):
    """A count skill that loads a 'model' before the run."""

    name = "preloading"

    @classmethod
    def preload(cls, params: BaseModel) -> None:
        LOADED.append(f"loaded before {len(JOURNAL)} lifecycle calls")


class Broken(Count):
    name = "broken"

    @classmethod
    def preload(cls, params: BaseModel) -> None:
        raise OSError("model.skops: no such file")


def _run(skill: str) -> tuple[Any, StubBackend]:
    registry = stub_registry()
    registry.add(Preloading.name, Preloading)
    registry.add(Broken.name, Broken)
    text = mission_text(f"""
        first: {{skill: {skill}, params: {{n: 3}}, on: {{succeeded: succeeded}}}}
    """)
    mission = load_mission_text(text, "m.yaml", registry, None)
    backend = StubBackend()
    return Runner(mission, backend).run(), backend


def test_preload_runs_once_per_state_before_any_skill_starts():
    JOURNAL.clear()
    LOADED.clear()
    result, _ = _run("preloading")
    assert result.outcome == "succeeded"
    assert LOADED == ["loaded before 0 lifecycle calls"]


def test_a_skill_that_cannot_load_what_it_needs_ends_the_run_before_anything_starts():
    JOURNAL.clear()
    result, _ = _run("broken")
    assert result.exit_code == 4 and "state 'first'" in result.failure and "no such file" in result.failure
    assert not [event for event in JOURNAL if event[0] == "start"]  # no skill started, nothing moved
