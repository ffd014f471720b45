"""Every benchmark runs, so none can rot: each ``bench_*.py`` beside this file (found by glob,
so benchmarks added later are covered) runs ``main(quick=True)`` in its own subprocess (no
global state leaks between them) and must return rows ``(measure, value, target)`` of strings
without raising. Quick modes take about 20 s each on a 2-core machine; nothing here times them
(benchmarks print ratios; tests do not assert timings)."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
BENCHMARKS = sorted(HERE.glob("bench_*.py"))
#: a quick benchmark that has not finished after this long is broken (they take ~20 s)
TIMEOUT_S = 600
RUNNER = ("import json, sys; sys.path.insert(0, {here!r}); import {name} as bench; rows = bench.main(quick=True); "
          "print('ROWS ' + json.dumps([list(row) for row in rows]))")


def _uses_the_cell(path: Path) -> bool:
    modules = {node.module or "" for node in ast.walk(ast.parse(path.read_text())) if isinstance(node, ast.ImportFrom)}
    return any(module.startswith(("hardware.sim", "skills.tools")) for module in modules)


def _main_takes_quick(path: Path) -> bool:
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.FunctionDef) and node.name == "main":
            names = [a.arg for a in node.args.args + node.args.kwonlyargs]
            return "quick" in names
    return False


#: benchmarks whose quick mode another test runs, with stronger checks on their rows
COVERED_ELSEWHERE = {"bench_pih_locate": "tests/pih/test_benchmarks.py", "bench_pih_learning": "tests/pih/test_benchmarks.py"}


@pytest.mark.slow
@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem, marks=[pytest.mark.sim] if _uses_the_cell(p) else [])
                                  for p in BENCHMARKS if p.stem not in COVERED_ELSEWHERE])
def test_benchmark_runs_in_quick_mode(path: Path) -> None:
    assert _main_takes_quick(path), f"{path.name}: give main() a `quick: bool = False` parameter"
    result = subprocess.run([sys.executable, "-c", RUNNER.format(here=str(HERE), name=path.stem)], cwd=REPO,
                            capture_output=True, text=True, timeout=TIMEOUT_S)
    assert result.returncode == 0, f"{path.name} --quick failed:\n{result.stderr[-4000:]}"
    lines = [line for line in result.stdout.splitlines() if line.startswith("ROWS ")]
    assert lines, f"{path.name}: main(quick=True) printed no rows"
    rows = json.loads(lines[-1][5:])
    assert rows and all(len(row) == 3 and all(isinstance(cell, str) for cell in row) for row in rows), rows
    assert not any("FAILED" in row[1] for row in rows), rows


def test_every_benchmark_is_found() -> None:
    assert {p.stem for p in BENCHMARKS} >= {"bench_cell", "bench_contact", "bench_executive", "bench_perception",
                                            "bench_perception_sim"}
