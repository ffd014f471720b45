"""Every blocking call in the project has a timeout (issue 8, class 4): a sweep over the four
packages' source for calls that can wait for ever. A call reviewed as bounded carries a
``# bounded: <why>`` comment on its line."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("executive", "skills", "perception", "hardware")
# method names that block until something happens, unless given a timeout
_WAITS = {"join": "Thread.join", "wait": "Event/Condition/Popen.wait", "get": "Queue.get",
          "acquire": "Lock.acquire", "communicate": "Popen.communicate", "result": "Future.result"}
_NEED_TIMEOUT_KW = {"run", "call", "check_call", "check_output", "create_connection", "urlopen"}


def _problems(path: Path, root: Path = REPO) -> list[str]:
    source = path.read_text()
    lines = source.splitlines()
    out = []
    for node in ast.walk(ast.parse(source, filename=str(path))):
        if not isinstance(node, ast.Call) or not isinstance(node.func, (ast.Attribute, ast.Name)):
            continue
        name = node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id
        kwargs = {k.arg for k in node.keywords}
        line = lines[node.lineno - 1]
        if "# bounded:" in line:
            continue
        where = f"{path.relative_to(root)}:{node.lineno}: {line.strip()}"
        if name in _WAITS and not node.args and "timeout" not in kwargs and isinstance(node.func, ast.Attribute):
            out.append(f"{where}  ({_WAITS[name]} without a timeout)")
        elif name in _NEED_TIMEOUT_KW and "timeout" not in kwargs and isinstance(node.func, ast.Attribute):
            base = node.func.value
            module = base.id if isinstance(base, ast.Name) else ""
            if module in ("subprocess", "socket", "request", "urllib"):
                out.append(f"{where}  ({module}.{name} without timeout=)")
        elif name == "select" and len(node.args) == 3:
            out.append(f"{where}  (select without a timeout)")
        elif name == "input" and isinstance(node.func, ast.Name):
            out.append(f"{where}  (input() waits for a person)")
    return out


def test_no_blocking_call_without_a_timeout():
    problems = [p for pkg in PACKAGES for path in sorted((REPO / pkg).rglob("*.py")) for p in _problems(path)]
    assert not problems, "calls that can wait for ever:\n" + "\n".join(problems)


def test_the_sweep_finds_what_it_looks_for(tmp_path: Path):
    sample = tmp_path / "sample.py"
    sample.write_text("import subprocess, threading\nt = threading.Thread()\nt.join()\n"
                      "subprocess.run(['ls'])\nt.join()  # bounded: a test sample\n")
    found = _problems(sample, tmp_path)
    assert len(found) == 2 and "Thread.join" in found[0] and "subprocess.run" in found[1]
