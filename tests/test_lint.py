"""Lint and types: ruff (pyflakes, pycodestyle, bugbear, pyupgrade, isort, comprehensions,
ruff's own rules; configured in pyproject.toml) and mypy (with the pydantic plugin) are clean on
the four packages. A new warning fails the suite."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PACKAGES = ["executive", "skills", "perception", "hardware"]


def test_ruff_is_clean():
    proc = subprocess.run([str(BIN / "ruff"), "check", "--output-format", "concise", *PACKAGES], cwd=REPO,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_is_clean():
    proc = subprocess.run([str(BIN / "mypy"), *PACKAGES], cwd=REPO, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-5000:] + proc.stderr[-2000:]


def test_no_package_silences_the_type_checker_and_the_core_has_no_oversized_class():
    import ast

    ignores, big = [], []
    for package in PACKAGES:
        for path in sorted((REPO / package).rglob("*.py")):
            ignores += [f"{path.relative_to(REPO)}:{i}" for i, line in enumerate(path.read_text().splitlines(), 1)
                        if "type: ignore" in line]
    for path in sorted((REPO / "executive").rglob("*.py")):
        text = path.read_text()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef) and node.end_lineno and node.end_lineno - node.lineno > 260:
                big.append(f"{path.relative_to(REPO)}:{node.lineno} {node.name} ({node.end_lineno - node.lineno} lines)")
    assert not ignores, ignores
    assert not big, big
