"""The skill contract (:mod:`executive.contract`), run over every registered skill (built-in or
plugin), in the spirit of scikit-learn's ``check_estimator``: declarations are sound, params
validate, the lifecycle works on the mock robot, ``tick`` returns the right type, ``stop`` is
idempotent and leaves the robot still. ``chargehand check-skill NAME`` runs the same checks."""

from __future__ import annotations

import pytest

from executive import contract
from executive.registry import load_skills

REGISTRY = load_skills()
SKILLS = sorted(REGISTRY.entries)
MAKE_BACKEND = contract.mock_backend_maker()


def test_every_installed_skill_loads():
    assert not REGISTRY.broken, REGISTRY.broken
    assert {"wait", "move_relative", "force_watchdog"} <= set(SKILLS)


@pytest.mark.parametrize("name", SKILLS)
def test_declarations(name: str):
    assert contract.check_declarations(REGISTRY.entries[name]) == []


@pytest.mark.parametrize("name", SKILLS)
def test_params_schema(name: str):
    assert contract.check_params_schema(REGISTRY.entries[name]) == []


@pytest.mark.parametrize("name", SKILLS)
def test_lifecycle_on_the_mock_robot(name: str):
    assert contract.check_lifecycle(REGISTRY.entries[name], MAKE_BACKEND) == []


@pytest.mark.parametrize("name", SKILLS)
def test_stop_brakes_a_running_motion(name: str):
    """``stop`` mid-motion must leave the robot stopped, not let the motion run to its end."""
    problems, skipped = contract.check_stop_brakes(REGISTRY.entries[name], MAKE_BACKEND)
    assert problems == []
    if skipped:
        pytest.skip(skipped)
