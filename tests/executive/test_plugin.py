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


def test_without_the_plugin_the_mission_names_the_missing_skill():
    proc = chargehand("validate", str(PLUGIN / "spiral_demo.yaml"))
    assert proc.returncode == 2 and "unknown skill 'spiral_search'" in proc.stderr
