from __future__ import annotations

import textwrap
from collections.abc import Callable
from typing import Any

import pytest

from executive.load import CheckedMission, load_mission_text
from executive.runner import Runner
from tests.executive import stubs


@pytest.fixture(autouse=True)
def _clear_journal() -> None:
    stubs.JOURNAL.clear()


def mission_text(states: str, outcomes: str = "[succeeded, failed, preempted]", extra: str = "") -> str:
    """A mission around ``states`` (YAML for root.states, indented freely)."""
    body = textwrap.indent(textwrap.dedent(states).strip("\n"), "    ")
    return f"name: t\nversion: 1\nrobot: {{backend: mock}}\n{extra}root:\n  outcomes: {outcomes}\n  states:\n{body}\n"


@pytest.fixture
def make_runner() -> Callable[..., Runner]:
    def make(states: str, outcomes: str = "[succeeded, failed, preempted]", extra: str = "",
             backend: Any = None, **kwargs: Any) -> Runner:
        mission: CheckedMission = load_mission_text(mission_text(states, outcomes, extra), "t.yaml",
                                                    stubs.stub_registry())
        return Runner(mission, backend or stubs.StubBackend(), **kwargs)

    return make
