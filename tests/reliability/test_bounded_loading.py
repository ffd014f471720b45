"""Loading is bounded, in time and memory (issue 8, class 2): mission files and ``--set``
values. Hostile documents answer with a located message and exit code 2, well under a second,
under a memory cap. (Perception's files, images and CSVs: tests/perception.)"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from executive.yaml12 import MAX_DEPTH, MAX_INT_DIGITS, MAX_NODES, MAX_SCALAR_CHARS
from tests.executive.helpers import REPO, chargehand

# Runs documents through the loader in a child process whose address space is capped, and
# reports what each gave and how long it took.
_PROBE = textwrap.dedent("""
    import json, resource, sys, time
    from executive.errors import MissionError
    from executive.yamlsrc import parse_yaml
    from executive.overrides import apply_overrides
    from executive.yamlsrc import Locator
    cap = int(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    out = []
    for doc in json.load(open(sys.argv[1])):
        t0 = time.process_time()  # CPU time: what the loader costs, whatever else the machine runs
        try:
            if doc["kind"] == "file":
                parse_yaml(doc["text"], "hostile.yaml")
            else:
                apply_overrides({"name": "m"}, Locator("m.yaml"), ["blackboard.x=" + doc["text"]])
            result, message = "ok", ""
        except MissionError as exc:
            result, message = "error", str(exc)
        out.append({"result": result, "message": message, "time_s": time.process_time() - t0})
    print(json.dumps(out))
""")
MEMORY_CAP_BYTES = 2 << 30  # 2 GiB of address space: numpy and libyaml fit, an expanded alias bomb does not


def _probe(tmp_path: Path, docs: list[dict[str, str]]) -> list[dict[str, object]]:
    path = tmp_path / "docs.json"
    path.write_text(json.dumps(docs))
    proc = subprocess.run([sys.executable, "-c", _PROBE, str(path), str(MEMORY_CAP_BYTES)], cwd=REPO,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


def _bomb(depth: int, width: int) -> str:
    lines = ['a0: &a0 ["lol"]']
    for i in range(1, depth + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


KNOWN = {
    "341-byte alias bomb": _bomb(9, 9),
    "10 000 levels of flow nesting": "[" * 10_000 + "]" * 10_000,
    "10 000 levels of block nesting": "".join(" " * i + "k:\n" for i in range(0, 10_000, 1))[:400_000],
    "a 5000-digit integer": "x: " + "7" * 5000,
    "a 2 MB scalar": "x: " + "a" * 2_000_000,
    "a set tag": "x: !!set {a, b}",
    "an object tag": "x: !!python/object/apply:os.system ['echo pwned']",
    "an alias that contains itself": "x: &l [1, *l]",
}


def test_known_hostile_documents_are_refused_quickly_with_a_location(tmp_path: Path):
    docs = [{"kind": "file", "text": text} for text in KNOWN.values()]
    docs += [{"kind": "set", "text": text} for text in KNOWN.values() if len(text) < 70_000]
    for (name, _), answer in zip([*KNOWN.items(), *[(k, v) for k, v in KNOWN.items() if len(v) < 70_000]],
                                 _probe(tmp_path, docs)):
        assert answer["result"] == "error", f"{name}: accepted"
        assert answer["time_s"] < 1.0, f"{name}: {answer['time_s']:.2f} s"
        message = str(answer["message"])
        assert message.startswith(("hostile.yaml:", "--set blackboard.x=")), f"{name}: {message}"


def test_the_limits_are_the_documented_ones():
    doc = (REPO / "docs" / "reliability.md").read_text()
    for value in (MAX_NODES, MAX_DEPTH, MAX_SCALAR_CHARS, MAX_INT_DIGITS):
        assert f"{value:,}".replace(",", " ") in doc or str(value) in doc


_piece = st.one_of(
    st.builds(lambda d, w: _bomb(d, w), st.integers(1, 12), st.integers(1, 12)),
    st.builds(lambda n: "x: " + "[" * n + "]" * n, st.integers(0, 3000)),
    st.builds(lambda n: "x: " + "{a: " * n + "1" + "}" * n, st.integers(0, 300)),
    st.builds(lambda n: "x: " + "9" * n, st.integers(1, 6000)),
    st.builds(lambda n: "x: '" + "q" * n + "'", st.integers(0, 300_000)),
    st.sampled_from(["x: !!set {a}", "x: !!omap [a: 1]", "x: !foo bar", "x: !!python/tuple [1]", "<<: *nope",
                     "x: &a 1\ny: *a", "x: 1e9", "x: .nan", "x: 0o17", "x: 1:20", "? [a]\n: 1", "x: |\n  text"]),
    st.text(max_size=300),
)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(batch=st.lists(st.lists(_piece, min_size=1, max_size=4), min_size=10, max_size=10))
def test_hostile_documents_load_or_fail_located_quickly_under_a_memory_cap(tmp_path_factory, batch: list[list[str]]):
    # ten generated documents per capped child process (a process per document would cost
    # a second of start-up each)
    texts = ["\n".join(pieces) for pieces in batch]
    tmp = tmp_path_factory.mktemp("hostile")
    for text, answer in zip(texts, _probe(tmp, [{"kind": "file", "text": t} for t in texts])):
        assert answer["time_s"] < 1.0, f"{answer['time_s']:.2f} s for {text[:200]!r}"
        if answer["result"] == "error":
            assert str(answer["message"]).startswith("hostile.yaml"), answer["message"]


def test_special_files_and_huge_files_are_refused_before_they_are_read(tmp_path: Path):
    fifo = tmp_path / "mission.fifo"
    os.mkfifo(fifo)
    huge = tmp_path / "huge.yaml"
    with huge.open("wb") as f:  # 2 GB, sparse: nothing is written to disk
        f.truncate(2 << 30)
    for path, expected in (("/dev/zero", "expected a regular file, found a character device"),
                           (str(fifo), "expected a regular file, found a pipe (FIFO)"),
                           (str(tmp_path), "expected a regular file, found a directory"),
                           (str(huge), "expected a file of at most 524288 bytes, found 2147483648 bytes")):
        proc = chargehand("validate", path, timeout=60)
        assert proc.returncode == 2 and f"{path}: {expected}" in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("value, expected", [
    ("x" * 70_000, "expected a value of at most 65536 bytes"),
    ("[" * 5000, "expected at most 64 levels of nesting"),
])
def test_set_values_are_bounded_like_files(value: str, expected: str):
    proc = chargehand("validate", "missions/mock_demo.yaml", "--set", f"blackboard.x={value}", timeout=60)
    assert proc.returncode == 2 and expected in proc.stderr and "Traceback" not in proc.stderr
