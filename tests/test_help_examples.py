"""Every example in every ``--help`` works: each ``chargehand ...`` line of every subcommand's
help (nested ones too, built-in and plugin) parses with the real parser; every file it reads
exists in the checkout, is written by an earlier example of the same help, or is one of the
user's own data files listed in :data:`USER_DATA`; and the examples that check without moving
(validate, skills, check-skill, graph, schema, demo check, inspect, runs on the mock robot)
exit 0. Recordings the examples write under ``runs/`` go to a temporary folder instead."""

from __future__ import annotations

import argparse
import glob
import shlex
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from executive.cli.main import build_parser
from executive.load import load_mission
from executive.registry import load_backends, load_skills
from tests.executive.helpers import chargehand

REPO = Path(__file__).resolve().parents[1]
OUTPUT_OPTIONS = {"-o", "--output", "--rrd", "--rrd-dir", "--annotate", "--ports-file", "--save-csv", "--dir"}
USER_DATA = {  # examples' stand-ins for the user's own photos, files and recordings from their robot
    "calib/", "calib/poses.csv", "tag.png", "frame.png", "insertions.csv", "hole.yaml",
    "K.yaml",  # the intrinsics `chargehand calibrate camera` writes (another command's help)
}
FILE_SUFFIXES = (".yaml", ".yml", ".csv", ".png", ".rrd", ".skops", ".json", ".obj", ".svg")


def _helps() -> Iterator[tuple[str, str]]:
    """(command path, help text) of the top level and of every subcommand, nested too."""
    def walk(parser: argparse.ArgumentParser, path: str) -> Iterator[tuple[str, str]]:
        yield path or "chargehand", parser.format_help()
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield from walk(sub, f"{path} {name}".strip())

    seen: set[str] = set()
    for path, text in walk(build_parser(), ""):
        if text not in seen:
            seen.add(text)
            yield path, text


def examples(text: str) -> list[str]:
    """The ``chargehand ...`` lines of a help text: continuations joined, comments, pipes,
    redirections and trailing notes in parentheses dropped."""
    out: list[str] = []
    lines = iter(text.splitlines())
    for line in lines:
        line = line.strip()
        if not line.startswith("chargehand "):
            continue
        while line.endswith("\\"):
            line = line[:-1].rstrip() + " " + next(lines).strip()
        for cut in ("  #", " | ", " > ", "   ("):
            line = line.split(cut)[0]
        out.append(line.strip())
    return out


HELPS = list(_helps())
CASES = [(path, i, line) for path, text in HELPS for i, line in enumerate(examples(text))]


def test_every_command_has_examples():
    without = [path for path, text in HELPS if path.count(" ") == 0 and path != "chargehand" and not examples(text)]
    # subcommands with their own subcommands (calibrate, demo) keep the examples on the parent
    assert without == [], f"add examples to the help of: {without}"
    assert len(CASES) > 40


def _inputs(argv: list[str]) -> Iterator[str]:
    for before, arg in zip(["", *argv], argv, strict=False):
        if before in OUTPUT_OPTIONS or arg.startswith("-"):
            continue
        if "/" in arg or arg.endswith(FILE_SUFFIXES):
            yield arg


def _outputs(line: str) -> set[str]:
    argv = shlex.split(line)
    return {arg for before, arg in zip(["", *argv], argv, strict=False) if before in OUTPUT_OPTIONS}


@pytest.mark.parametrize(("path", "index", "line"), CASES, ids=[f"{p}[{i}]" for p, i, _ in CASES])
def test_the_example_parses_and_its_files_exist(path: str, index: int, line: str):
    argv = shlex.split(line)[1:]
    args = build_parser().parse_args(argv)  # argparse exits (failing the test) on a wrong option
    _check_mission(args)
    earlier = set().union(*(_outputs(x) for x in examples(dict(HELPS)[path])[:index]))
    missing = [arg for arg in _inputs(argv)
               if not glob.glob(str(REPO / arg)) and arg not in earlier and arg not in USER_DATA]
    assert not missing, f"{path} --help: '{line}' names files that do not exist: {missing}"


def _check_mission(args: argparse.Namespace) -> None:
    """The mission an example names is valid with the example's overrides, as the command
    would check it (raises MissionError otherwise)."""
    missions = getattr(args, "missions", None) or [getattr(args, "mission", None)]
    for mission in missions:
        if not isinstance(mission, str) or not mission.endswith(".yaml"):
            continue
        overrides = list(getattr(args, "overrides", None) or [])
        if getattr(args, "backend", None):
            overrides.append(f"robot.backend={args.backend}")
        if getattr(args, "host", None):  # as `chargehand run` does
            overrides.append(f"robot.settings.ur.host={args.host}")
        for path in sorted(glob.glob(str(REPO / mission))):
            load_mission(path, load_skills(), load_backends(), overrides)


def _runnable(line: str) -> bool:
    argv = shlex.split(line)[1:]
    if argv[0] in ("validate", "skills", "check-skill", "schema", "inspect", "new-skill"):
        return True
    if argv[0] == "graph":
        return "svg" not in argv or shutil.which("dot") is not None
    if argv[:2] == ["demo", "check"]:
        return True
    backend = argv[argv.index("--backend") + 1] if "--backend" in argv else ""
    return argv[0] == "run" and (backend == "mock" or (not backend and "mock" in argv[1]))


RUNNABLE = sorted({line: path for path, _, line in reversed(CASES) if _runnable(line)}.items())
"""(line, the first help that shows it)."""


def test_the_checks_run():
    assert sum(1 for line, _ in RUNNABLE if line.startswith("chargehand validate")) >= 2
    assert any(line.startswith("chargehand inspect") for line, _ in RUNNABLE)


@pytest.mark.parametrize(("line", "path"), RUNNABLE, ids=[x for x, _ in RUNNABLE])
def test_the_example_exits_0(path: str, line: str, tmp_path: Path):
    if line.startswith("chargehand inspect"):  # the recording an earlier example of this help writes
        producer = next(x for x in examples(dict(HELPS)[path]) if shlex.split(line)[2] in _outputs(x))
        made = chargehand(*_localized(producer, tmp_path))
        assert made.returncode == 0, made.stdout + made.stderr
    proc = chargehand(*_localized(line, tmp_path))
    assert proc.returncode == 0, f"{line}: exit {proc.returncode}\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"


def _localized(line: str, tmp_path: Path) -> list[str]:
    """The example's arguments, shell globs expanded from the checkout, ``runs/`` and outputs
    moved to ``tmp_path``."""
    out: list[str] = []
    argv = shlex.split(line)[1:]
    for before, arg in zip(["", *argv], argv, strict=False):
        if arg.startswith("runs/"):
            out.append(str(tmp_path / arg))
        elif before in OUTPUT_OPTIONS:
            out.append(str(tmp_path / Path(arg).name))
        elif "*" in arg:
            out += sorted(glob.glob(str(REPO / arg)))
        else:
            out.append(arg)
    return out
