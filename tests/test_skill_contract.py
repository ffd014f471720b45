"""The skill contract, run over every registered skill (built-in or plugin), in the spirit of
scikit-learn's ``check_estimator``: declarations are sound, params validate, the lifecycle
works on the mock robot, ``tick`` returns the right type, ``stop`` is idempotent and leaves
the robot still."""

from __future__ import annotations

import re
from typing import Any

import pytest
from pydantic import BaseModel

from executive.blackboard import Blackboard
from executive.mission import LimitsSpec
from executive.registry import load_skills
from executive.skill import FAILED, Done, SkillContext, _Running
from executive.validation import parse
from hardware.interface import MotionStatus
from skills.backends.mock import MockBackendFactory

NAME = re.compile(r"^[a-z][a-z0-9_]*$")
REGISTRY = load_skills()
SKILLS = sorted(REGISTRY.entries)


def test_every_installed_skill_loads():
    assert not REGISTRY.broken, REGISTRY.broken
    assert {"wait", "move_relative", "force_watchdog"} <= set(SKILLS)


@pytest.mark.parametrize("name", SKILLS)
def test_declarations(name: str):
    cls = REGISTRY.entries[name]
    assert cls.name == name and NAME.match(name)
    assert cls.outcomes and len(set(cls.outcomes)) == len(cls.outcomes)
    assert all(NAME.match(o) for o in cls.all_outcomes())
    assert set(cls.failures) <= set(cls.outcomes)
    assert cls.summary(), "the class docstring is the skill's description"
    assert all(NAME.match(k) for k in cls.reads + cls.writes)


@pytest.mark.parametrize("name", SKILLS)
def test_params_schema(name: str):
    cls = REGISTRY.entries[name]
    assert issubclass(cls.Params, BaseModel)
    assert cls.Params.model_config.get("extra") == "forbid", "unknown params must be refused"
    schema = cls.Params.model_json_schema()
    assert schema["type"] == "object"
    for field, info in cls.Params.model_fields.items():
        assert info.description, f"param '{field}' has no doc"
    params, _ = cls.contract_example()
    parse(cls.Params, params)


def _started(name: str) -> tuple[Any, SkillContext, Any, list[float]]:
    """The skill built from its contract example and started on a fresh mock robot:
    (skill, ctx, backend, clock) - the clock is a one-element list the test advances."""
    cls = REGISTRY.entries[name]
    raw, blackboard = cls.contract_example()
    params = parse(cls.Params, raw)
    backend = MockBackendFactory().create(None, LimitsSpec(), seed=0)
    clock = [0.0]
    view = Blackboard(blackboard).view(cls.name, cls.blackboard_reads(params), cls.blackboard_writes(params))
    ctx = SkillContext(robot=backend.robot, blackboard=view, limits=LimitsSpec(), state_path=cls.name,
                       now_s=lambda: clock[0], log=lambda level, text: None, publish=lambda r: None)
    skill = cls(params)
    skill.start(ctx)
    return skill, ctx, backend, clock


@pytest.mark.parametrize("name", SKILLS)
def test_lifecycle_on_the_mock_robot(name: str):
    cls = REGISTRY.entries[name]
    skill, ctx, backend, clock = _started(name)
    status: Any = None
    for _ in range(200):
        status = skill.tick(ctx)
        assert isinstance(status, (_Running, Done)), f"tick() returned {status!r}"
        if isinstance(status, Done):
            assert status.outcome in cls.all_outcomes()
            assert isinstance(status.reason, str)
            break
        backend.step(0.008)
        clock[0] += 0.008
    skill.stop(ctx)
    skill.stop(ctx)  # idempotent
    backend.step(0.008)
    for _ in range(200):  # whatever it was doing, the robot comes to rest
        if backend.robot.state().motion is not MotionStatus.MOVING:
            break
        backend.step(0.008)
    assert backend.robot.state().motion is not MotionStatus.MOVING
    if isinstance(status, Done) and status.outcome == FAILED:
        assert status.reason, "a failure says why"


@pytest.mark.parametrize("name", SKILLS)
def test_stop_brakes_a_running_motion(name: str):
    """``stop`` mid-motion must leave the robot stopped, not let the motion run to its end."""
    skill, ctx, backend, clock = _started(name)
    moving = False
    for _ in range(6):
        status = skill.tick(ctx)
        if isinstance(status, Done):
            break
        backend.step(0.008)
        clock[0] += 0.008
        if backend.robot.state().motion is MotionStatus.MOVING:
            moving = True
            break
    if not moving:
        pytest.skip(f"{name} does not move the robot in its first ticks")
    skill.stop(ctx)
    for _ in range(250):
        if backend.robot.state().motion is not MotionStatus.MOVING:
            break
        backend.step(0.008)
    assert backend.robot.state().motion in (MotionStatus.STOPPED, MotionStatus.PROTECTIVE_STOP), \
        f"{name}.stop() let the motion finish ({backend.robot.state().motion.value})"
