"""Tools for skill authors through the real command line: ``chargehand check-skill`` (the
contract checks of :mod:`executive.contract` on an installed skill) and ``chargehand
new-skill`` (a plugin skeleton that installs, validates, passes the contract and runs)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.executive.helpers import chargehand

_PLUGIN = '''
from executive.params import param
from executive.skill import RUNNING, Done, Skill, SkillParams


class NeedsParams(SkillParams):
    distance_m: float = param(unit="m", gt=0, le=0.1, doc="how far")


class NoExample(Skill[NeedsParams]):
    """Has a required param and no contract_example()."""

    name = "no_example"
    Params = NeedsParams

    def tick(self, ctx):
        return Done("succeeded")


class Runaway(Skill):
    """Starts a long move and does not stop it in stop()."""

    name = "runaway"

    def start(self, ctx):
        target = ctx.robot.state().tcp2base.copy()
        target[2, 3] -= 0.1
        ctx.robot.move_linear(target, 0.05, 0.5)

    def tick(self, ctx):
        return RUNNING


class BadOutcome(Skill):
    """Returns an outcome it never declared."""

    name = "bad_outcome"

    def tick(self, ctx):
        return Done("maybe")
'''


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """A PYTHONPATH with an 'installed' distribution of three broken-contract skills."""
    root = tmp_path_factory.mktemp("site")
    (root / "contract_stubs.py").write_text(textwrap.dedent(_PLUGIN))
    info = root / "contract_stubs-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: contract-stubs\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[chargehand.skills]\nno_example = contract_stubs:NoExample\nrunaway = contract_stubs:Runaway\n"
        "bad_outcome = contract_stubs:BadOutcome\n")
    return {"PYTHONPATH": str(root)}


def test_a_builtin_skill_passes():
    proc = chargehand("check-skill", "move_relative", "wait")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "move_relative: passes the skill contract" in proc.stdout
    assert "  stop_brakes: passed" in proc.stdout
    assert "wait: passes the skill contract" in proc.stdout and "  stop_brakes: skipped" in proc.stdout


def test_an_unknown_skill_is_invalid_input():
    proc = chargehand("check-skill", "move_relativ")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "unknown skill 'move_relativ'" in proc.stderr and "move_relative" in proc.stderr


def test_required_params_without_an_example_say_what_to_add(site: dict[str, str]):
    proc = chargehand("check-skill", "no_example", env=site)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr and "pydantic" not in proc.stdout
    assert ("skill 'no_example' has required params (distance_m) but no contract_example(): add a classmethod "
            "contract_example(cls) -> tuple[dict, dict]") in proc.stdout
    assert "params.distance_m: Field required" in proc.stdout
    assert "  lifecycle: skipped" in proc.stdout and "no_example: FAILS the skill contract (params)" in proc.stdout


def test_a_stop_that_does_not_brake_fails(site: dict[str, str]):
    proc = chargehand("check-skill", "runaway", env=site)
    assert proc.returncode == 1
    assert "  stop_brakes: failed" in proc.stdout
    assert "stop() in mid-motion let the motion finish" in proc.stdout


def test_an_undeclared_outcome_fails(site: dict[str, str]):
    proc = chargehand("check-skill", "bad_outcome", "wait", env=site)
    assert proc.returncode == 1
    assert "tick() returned undeclared outcome 'maybe'; declared: ['succeeded', 'failed']" in proc.stdout
    assert "wait: passes the skill contract" in proc.stdout


@pytest.mark.parametrize(("name", "message"), [
    ("ProbeEdge", "expected a Python identifier in lower_case_with_underscores"),
    ("9lives", "expected a Python identifier in lower_case_with_underscores"),
    ("probe-edge", "expected a Python identifier in lower_case_with_underscores"),
    ("class", "not a keyword"),
    ("move_relative", "a skill of that name is already installed"),
])
def test_new_skill_refuses_a_bad_name(tmp_path: Path, name: str, message: str):
    proc = chargehand("new-skill", name, "--dir", str(tmp_path))
    assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_new_skill_refuses_an_existing_folder(tmp_path: Path):
    (tmp_path / "chargehand-probe_edge").mkdir()
    proc = chargehand("new-skill", "probe_edge", "--dir", str(tmp_path))
    assert proc.returncode == 2 and "already exists" in proc.stderr


def _pip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "pip", *args], capture_output=True, text=True, timeout=600)


def _can_build_without_isolation() -> bool:
    """setuptools builds editable wheels offline when it has ``bdist_wheel`` (>= 70.1, or the
    ``wheel`` package beside it)."""
    import importlib.util

    return importlib.util.find_spec("wheel") is not None or importlib.util.find_spec("setuptools.command.bdist_wheel") \
        is not None


@pytest.mark.slow
def test_new_skill_installs_validates_passes_and_runs(tmp_path: Path):
    made = chargehand("new-skill", "probe_edge", "--dir", str(tmp_path))
    assert made.returncode == 0, made.stderr
    root = tmp_path / "chargehand-probe_edge"
    mission = root / "missions/probe_edge_mock.yaml"
    assert mission.is_file() and (root / "tests/test_probe_edge.py").is_file()
    isolation = ["--no-build-isolation"] if _can_build_without_isolation() else []
    installed = _pip("install", "--quiet", "--no-deps", *isolation, "-e", str(root))
    assert installed.returncode == 0, installed.stderr
    try:
        validated = chargehand("validate", str(mission))
        assert validated.returncode == 0, validated.stderr
        checked = chargehand("check-skill", "probe_edge")
        assert checked.returncode == 0, checked.stdout + checked.stderr
        assert "probe_edge: passes the skill contract" in checked.stdout
        run = chargehand("run", str(mission), "--backend", "mock", "--no-rrd")
        assert run.returncode == 0, run.stdout + run.stderr
        assert "[contact]" in run.stdout and "outcome: succeeded" in run.stdout
        tests = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(root / "tests")],
                               cwd=root, capture_output=True, text=True, timeout=600)
        assert tests.returncode == 0, tests.stdout + tests.stderr
    finally:
        _pip("uninstall", "-y", "chargehand-probe-edge")
