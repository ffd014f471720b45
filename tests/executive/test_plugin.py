"""A third-party skill package is found after `pip install`, with no change to chargehand."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.executive.helpers import REPO, chargehand

PLUGIN = REPO / "docs/examples/spiral_plugin"


@pytest.fixture(scope="module")
def plugin_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    target = tmp_path_factory.mktemp("site")
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
                           str(target), str(PLUGIN)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return target


def test_plugin_skill_is_listed_validated_and_run(plugin_site: Path):
    env = {"PYTHONPATH": str(plugin_site)}
    listed = chargehand("skills", "spiral_search", env=env)
    assert listed.returncode == 0 and "(chargehand-spiral-search)" in listed.stdout
    assert "pitch_m (float [m], default 0.001" in listed.stdout
    mission = PLUGIN / "spiral_demo.yaml"
    assert chargehand("validate", str(mission), env=env).returncode == 0
    run = chargehand("run", str(mission), "--no-rrd", env=env)
    # the mock's wall has no hole: the search must sweep to its radius and report not_found
    assert run.returncode == 1 and "failing state: search (not_found: no hole within 3.0 mm)" in run.stdout


@pytest.mark.sim
def test_plugin_skill_runs_in_the_simulated_cell_with_a_recording(plugin_site: Path, tmp_path: Path):
    env = {"PYTHONPATH": str(plugin_site)}
    checked = chargehand("check-skill", "spiral_search", env=env)
    assert checked.returncode == 0 and "spiral_search: passes the skill contract" in checked.stdout
    rrd = tmp_path / "spiral_sim.rrd"
    run = chargehand("run", str(PLUGIN / "spiral_sim.yaml"), "--seed", "3", "--rrd", str(rrd), env=env)
    # the cover is shut: the search presses on it, finds no hole and the mission backs off
    assert run.returncode == 0, run.stdout + run.stderr
    assert "[contact]" in run.stdout and "[not_found] - no hole within 3.0 mm -> back_off" in run.stdout
    summary = chargehand("inspect", str(rrd), env=env)
    assert summary.returncode == 0 and "search" in summary.stdout


def test_without_the_plugin_the_mission_names_the_missing_skill():
    proc = chargehand("validate", str(PLUGIN / "spiral_demo.yaml"))
    assert proc.returncode == 2 and "unknown skill 'spiral_search'" in proc.stderr


def _broken_site(tmp_path: Path) -> Path:
    """An installed distribution whose skill entry point cannot be imported."""
    info = tmp_path / "broken_skills-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-skills\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[chargehand.skills]\nbroken_push = broken_skills_missing.mod:Push\n")
    return tmp_path


def test_a_skill_that_fails_to_import_is_reported_with_the_reason(tmp_path: Path):
    env = {"PYTHONPATH": str(_broken_site(tmp_path))}
    listed = chargehand("skills", env=env)
    assert listed.returncode == 0
    assert "broken_push: FAILED TO LOAD: ModuleNotFoundError: No module named 'broken_skills_missing'" in listed.stdout
    mission = tmp_path / "m.yaml"
    mission.write_text("name: m\nversion: 1\nrobot: {backend: mock}\nroot:\n  outcomes: [succeeded, failed]\n"
                       "  states:\n    a: {skill: broken_push}\n")
    proc = chargehand("validate", str(mission), env=env)
    assert proc.returncode == 2
    assert "skill 'broken_push' is installed but failed to load: ModuleNotFoundError" in proc.stderr
