"""The peg-in-hole benchmarks run in quick mode (so they cannot rot) and their rows say what
they measured."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.sim, pytest.mark.slow]
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


def test_locate_benchmark_quick():
    rows = {name: value for name, value, _ in importlib.import_module("bench_pih_locate").main(quick=True)}
    assert rows["faceplate found (placements)"] == "4 of 4"
    worst_mm = float(rows["position error median / max"].split("/")[1].split()[0])
    assert worst_mm < 2.0


def test_learning_benchmark_quick():
    rows = {name: value for name, value, _ in importlib.import_module("bench_pih_learning").main(quick=True)}
    assert "runs that failed" not in rows
    assert rows["learning cycles that succeeded"] == "2 of 2"
    assert float(rows["peak force over all cycles"].split()[0]) < 50
