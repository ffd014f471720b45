"""The command line as a user meets it: help, validate, run on bad input, skills, schema, graph."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import jsonschema
import pytest
import yaml

from executive.yamlsrc import MissionLoader

from tests.executive.helpers import REPO, chargehand

MISSIONS = sorted((REPO / "missions").glob("*.yaml"))
MALFORMED = REPO / "tests/executive/malformed"


def test_help_of_every_subcommand_has_examples():
    top = chargehand("--help")
    assert top.returncode == 0
    names = ["run", "validate", "inspect", "skills", "graph", "schema"]
    for name in names:
        assert name in top.stdout
        sub = chargehand(name, "--help")
        assert sub.returncode == 0 and "examples:" in sub.stdout, name


def test_no_subcommand_prints_help_and_exits_2():
    proc = chargehand()
    assert proc.returncode == 2 and "COMMAND" in proc.stdout


@pytest.mark.parametrize("mission", MISSIONS, ids=[m.stem for m in MISSIONS])
def test_every_shipped_mission_validates(mission: Path):
    proc = chargehand("validate", str(mission))
    assert proc.returncode == 0, proc.stderr
    assert ": ok: mission" in proc.stdout


def test_validate_reports_every_problem_with_file_line_col(tmp_path: Path):
    proc = chargehand("validate", str(MALFORMED / "25_many_errors.yaml"))
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if "25_many_errors.yaml:" in line]
    assert len(lines) == 4 and all(":" in line.split(".yaml:")[1] for line in lines)
    assert "4 problems found" in proc.stderr and "Traceback" not in proc.stderr


def test_run_refuses_a_bad_mission_before_anything_moves(tmp_path: Path):
    proc = chargehand("run", str(MALFORMED / "07_param_range.yaml"), "--rrd", str(tmp_path / "x.rrd"))
    assert proc.returncode == 2
    assert "params.speed_mps: expected a value greater than 0 m/s, found -0.1" in proc.stderr
    assert "nothing was run" in proc.stderr
    assert not (tmp_path / "x.rrd").exists() and "Traceback" not in proc.stderr


@pytest.mark.parametrize("args, message", [
    (["--rate-hz", "600"], "--rate-hz: expected 1 to 500 Hz, found 600"),
    (["--set", "approach.params.speed_mps=fast"], "params.speed_mps: expected a number (m/s), found 'fast'"),
    (["--backend", "nosuch"], "robot.backend: backend 'nosuch' is not installed"),
    (["--preset", "fild"], "--preset fild: robot.settings.sim.field.preset: expected one of 'off' or 'field', "
                           "found 'fild'"),
])
def test_run_refuses_bad_command_line_values(tmp_path: Path, args: list[str], message: str):
    proc = chargehand("run", "missions/mock_demo.yaml", "--no-rrd", *args)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


def test_run_on_a_missing_file_is_invalid_input():
    proc = chargehand("run", "missions/nope.yaml")
    assert proc.returncode == 2 and "missions/nope.yaml: cannot read file" in proc.stderr


def test_skills_lists_params_with_units_and_outcomes():
    proc = chargehand("skills")
    assert proc.returncode == 0
    assert "move_relative:" in proc.stdout and "speed_mps (float [m/s], default 0.05" in proc.stdout
    assert "outcomes: succeeded, contact, failed" in proc.stdout
    data = json.loads(chargehand("skills", "--json").stdout)
    by_name = {d["name"]: d for d in data}
    assert by_name["wait"]["params"][0]["unit"] == "s"
    assert chargehand("skills", "nosuch").returncode == 2


def test_schema_accepts_every_shipped_mission_and_rejects_structural_errors():
    proc = chargehand("schema")
    assert proc.returncode == 0
    schema = json.loads(proc.stdout)
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    for mission in MISSIONS:
        errors = list(validator.iter_errors(yaml.load(mission.read_text(), Loader=MissionLoader)))
        assert not errors, (mission, [e.message for e in errors])
    # YAML 1.2 booleans, as editors read them. These files break the structure (keys, types,
    # ranges, names, skills, backends): the schema must reject each, as the loader does
    structural = ["03_unknown_top_key", "04_unknown_state_key", "05_unknown_skill", "06_param_type",
                  "07_param_range", "08_unknown_param", "09_missing_param", "14_state_without_kind",
                  "15_two_kinds", "17_limit_type", "22_bad_state_name", "23_rate_out_of_range",
                  "24_unknown_backend", "25_many_errors", "29_backend_settings", "31_not_a_mapping"]
    for stem in structural:
        doc = yaml.load((MALFORMED / f"{stem}.yaml").read_text(), Loader=MissionLoader)
        assert list(validator.iter_errors(doc)), f"schema accepts {stem}"


def test_graph_draws_every_state(tmp_path: Path):
    proc = chargehand("graph", "missions/mock_demo.yaml", "--format", "mermaid")
    assert proc.returncode == 0, proc.stderr
    for state in ("approach", "touch/motion", "touch/watchdog", "back_off", "hold"):
        assert state in proc.stdout
    dot = chargehand("graph", "missions/mock_demo.yaml", "--format", "dot")
    assert dot.returncode == 0 and dot.stdout.lstrip().startswith("digraph")
    svg = chargehand("graph", "missions/mock_demo.yaml", "--format", "svg", "-o", str(tmp_path / "g.svg"))
    if shutil.which("dot") is None:
        assert svg.returncode == 2 and "needs Graphviz" in svg.stderr
    else:
        assert svg.returncode == 0 and "<svg" in (tmp_path / "g.svg").read_text()


def test_inspect_json(tmp_path: Path):
    rrd = tmp_path / "r.rrd"
    assert chargehand("run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--quiet").returncode == 0
    data = json.loads(chargehand("inspect", str(rrd), "--json").stdout)
    assert data["outcome"] == "succeeded" and data["phases"][0]["state"] == "approach"
    assert data["sim_time_s"] > 4 and data["wall_time_s"] > 0
