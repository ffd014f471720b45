"""The README's entity table is what a real EV-mission recording contains: every documented
entity is in the recording, and every recorded entity is documented."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from executive.observers.rerun_recorder import read_rows
from tests.executive.helpers import REPO, chargehand

TABLE_HEAD = "What a recording of the EV mission contains"
MESH_ROOTS = ("world/ur5", "world/charging_port")   # URDF meshes: a subtree per link
CONDITIONAL = ("only when", "failed runs only")     # rows the successful EV run need not have


def readme_rows() -> list[tuple[list[str], str]]:
    """(entity paths, content) of each row of the README's entity table."""
    text = (REPO / "README.md").read_text()
    table = text.split(TABLE_HEAD, 1)[1].split("\n\n")[1]
    rows = []
    for line in table.splitlines()[2:]:
        first, content = line.strip("|").split("|", 1)
        rows.append((re.findall(r"`([^`]+)`", first), content.strip()))
    return rows


def _pattern(path: str) -> re.Pattern[str]:
    """``executive/regions/<region>`` matches ``/executive/regions/insert/plug_in``."""
    return re.compile("/" + re.sub(r"<[^>]+>", "[^/]+(/[^/]+)?", re.escape(path)) + "$")


def recorded_entities(rrd: Path) -> set[str]:
    import rerun as rr

    return {str(chunk.entity_path) for chunk in rr.chunk.RrdReader(str(rrd)).stream().to_chunks()}


@pytest.fixture(scope="module")
def ev_rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    rrd = tmp_path_factory.mktemp("ev") / "ev.rrd"
    proc = chargehand("run", "missions/ev_charging.yaml", "--seed", "1", "--rrd", str(rrd), "--quiet", timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return rrd


def test_the_table_parses():
    rows = readme_rows()
    assert len(rows) > 20 and all(paths for paths, _ in rows)
    assert _pattern("executive/regions/<region>").match("/executive/regions/insert/plug_in")


@pytest.mark.sim
@pytest.mark.slow
def test_every_entity_the_readme_lists_is_in_an_ev_recording_and_back(ev_rrd: Path):
    recorded = recorded_entities(ev_rrd)
    missing = []
    for paths, content in readme_rows():
        for path in paths:
            if content.startswith(CONDITIONAL):  # not in a successful run; a typo would still show
                sources = "".join(p.read_text() for d in ("executive", "skills") for p in (REPO / d).rglob("*.py"))
                assert f'"{path}"' in sources, f"{path}: in the README, logged nowhere"
            elif not any(_pattern(path).match(e) for e in recorded):
                missing.append(path)
    assert missing == [], f"in the README but not in the recording: {missing}"
    documented = [_pattern(p) for paths, _ in readme_rows() for p in paths]
    undocumented = sorted(e for e in recorded
                          if e != "/__properties" and not e.endswith("/tf_static")
                          and not any(e == f"/{m}" or e.startswith(f"/{m}/") for m in MESH_ROOTS)
                          and not any(p.match(e) for p in documented))
    assert undocumented == [], f"recorded but not in the README: {undocumented}"


def test_a_failed_mock_run_has_the_failure_entities_the_readme_lists(tmp_path: Path):
    rrd = tmp_path / "fail.rrd"
    proc = chargehand("run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--quiet",
                      "--set", "hold.params.max_force_n=0.01")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    (paths,) = [paths for paths, content in readme_rows() if content.startswith("failed runs only")]
    for path in paths:
        assert len(read_rows(rrd, f"/{path}")) == 1, path
