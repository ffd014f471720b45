"""Imports point one way: perception and hardware import nothing of ours; the executive
imports neither skills, hardware nor perception (it finds them through entry points); skills
use the executive's protocols, hardware and perception; nothing imports the CLI."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
OURS = {"executive", "skills", "perception", "hardware"}
ALLOWED = {
    "perception": {"perception"},
    "hardware": {"hardware"},
    "executive": {"executive"},
    "skills": {"skills", "executive", "hardware", "perception"},
}


def imports_of(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.lineno, node.module))
    return found


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_imports_point_one_way(package: str):
    bad = []
    for path in sorted((REPO / package).rglob("*.py")):
        for line, module in imports_of(path):
            top = module.split(".")[0]
            if top in OURS and top not in ALLOWED[package]:
                bad.append(f"{path.relative_to(REPO)}:{line}: imports {module}")
            if module.startswith("executive.cli") and not str(path.relative_to(REPO)).startswith("executive/cli"):
                bad.append(f"{path.relative_to(REPO)}:{line}: imports the CLI ({module})")
    assert not bad, "\n".join(bad)


def test_no_relative_imports_hide_dependencies():
    rel = [f"{p.relative_to(REPO)}:{n.lineno}" for pkg in OURS for p in (REPO / pkg).rglob("*.py")
           for n in ast.walk(ast.parse(p.read_text())) if isinstance(n, ast.ImportFrom) and n.level > 0]
    assert not rel, rel


def test_every_module_is_listed_in_the_architecture_doc():
    doc = (REPO / "docs" / "architecture.md").read_text()
    missing = [str(p.relative_to(REPO)) for pkg in sorted(OURS) for p in sorted((REPO / pkg).rglob("*.py"))
               if f"`{p.relative_to(REPO)}`" not in doc]
    assert not missing, f"add a line to docs/architecture.md for: {missing}"
