"""Demonstration files: a round trip keeps every number; every malformed file is refused with
file:line and the column; reading is bounded."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skills.pih import demo_file
from skills.pih.demo_file import DemoFileError, Demonstration, load_demonstration, save_demonstration

ASSETS = Path(__file__).resolve().parents[2] / "missions" / "assets"


def small_demo(n: int = 50) -> Demonstration:
    t = np.arange(n) * 0.008
    pos = np.column_stack([np.zeros(n), 0.001 * np.sin(t), -0.02 + 0.03 * t / t[-1]])
    q = np.tile([0.0, 0.0, 0.1736482, 0.9848078], (n, 1))
    wrench = np.column_stack([np.linspace(0, 3, n), np.zeros((n, 4)), np.full(n, 0.01)])
    hole = np.eye(4)
    hole[:3, 3] = (0.45, 0.1, 0.02)
    return Demonstration(t, pos, q, wrench, "unit", "round", "round", 125.0, hole, source="a test")


def test_round_trip(tmp_path):
    path = tmp_path / "d.csv"
    demo = small_demo()
    save_demonstration(path, demo)
    back = load_demonstration(path)
    assert np.allclose(back.t_s, demo.t_s) and np.allclose(back.position_m, demo.position_m, atol=1e-9)
    assert np.allclose(back.q_xyzw, demo.q_xyzw, atol=1e-6) and np.allclose(back.wrench, demo.wrench, atol=1e-6)
    assert (back.task, back.peg, back.hole, back.rate_hz, back.source) == ("unit", "round", "round", 125.0, "a test")
    assert np.allclose(back.hole2base, demo.hole2base) and len(back.sha256) == 64


def _broken(tmp_path: Path, edit) -> Path:
    path = tmp_path / "d.csv"
    save_demonstration(path, small_demo())
    lines = path.read_text().splitlines()
    edit(lines)
    path.write_text("\n".join(lines) + "\n")
    return path


def _row(lines: list[str], i: int, col: int, value: str) -> None:
    start = next(k for k, line in enumerate(lines) if line.startswith("t_s,"))
    cells = lines[start + 1 + i].split(",")
    cells[col] = value
    lines[start + 1 + i] = ",".join(cells)


def _line_of(path: Path, prefix: str) -> int:
    return next(k for k, line in enumerate(path.read_text().splitlines(), 1) if line.startswith(prefix))


@pytest.mark.parametrize(("edit", "message"), [
    (lambda ls: _row(ls, 3, 10, "nan"), "column 'fz_n': expected a finite number, found 'nan'"),
    (lambda ls: _row(ls, 4, 2, "x"), "column 'y_m': expected a number, found 'x'"),
    (lambda ls: _row(ls, 5, 0, "0.0"), "column 't_s': expected times to increase"),
    (lambda ls: _row(ls, 6, 7, "0.5"), "expected a unit quaternion"),
    (lambda ls: ls.__setitem__(-1, ls[-1] + ",1"), "expected 14 values, found 15"),
])
def test_bad_rows_are_refused_with_the_line(tmp_path, edit, message):
    path = _broken(tmp_path, edit)
    with pytest.raises(DemoFileError, match=message) as info:
        load_demonstration(path)
    assert str(info.value).startswith(f"{path}:")
    line = int(str(info.value).split(":")[1])
    assert path.read_text().splitlines()[line - 1][0].isdigit()  # the line named is a data row


@pytest.mark.parametrize(("edit", "message"), [
    (lambda ls: ls.__setitem__(ls.index("# peg: round"), "# peg: hexagon"),
     "header field 'peg': expected round or square"),
    (lambda ls: ls.__setitem__(ls.index("# frame: hole"), "# frame: base"), "header field 'frame'"),
    (lambda ls: ls.insert(3, "# colour: red"), "header: unknown field 'colour'"),
    (lambda ls: ls.__setitem__(0, "t_s,x_m"), ":1: expected the first line"),
])
def test_bad_headers_are_refused_with_the_line(tmp_path, edit, message):
    path = _broken(tmp_path, edit)
    with pytest.raises(DemoFileError, match=message) as info:
        load_demonstration(path)
    if "peg" in message:
        assert f":{_line_of(path, '# peg:')}:" in str(info.value)


def test_reading_is_bounded(tmp_path, monkeypatch):
    path = tmp_path / "d.csv"
    save_demonstration(path, small_demo(50))
    monkeypatch.setattr(demo_file, "MAX_ROWS", 20)
    with pytest.raises(DemoFileError, match="more than 20 samples"):
        load_demonstration(path)
    monkeypatch.setattr(demo_file, "MAX_BYTES", 1000)
    with pytest.raises(DemoFileError, match="more than the 1000"):
        load_demonstration(path)
    with pytest.raises(DemoFileError, match="cannot read it"):
        load_demonstration(tmp_path / "missing.csv")


@pytest.mark.parametrize("name", ["pih_round_demo.csv", "pih_square_demo.csv"])
def test_the_shipped_demonstrations_load(name):
    demo = load_demonstration(ASSETS / name)
    assert demo.peg in name and demo.duration_s > 8 and demo.rate_hz == 125.0
    assert demo.position_m[0, 2] < -0.005 < 0.018 < demo.position_m[-1, 2]  # from above the plate to the bottom
    assert "simulated scripted demonstrator" in demo.source and demo.command.startswith("chargehand demo record")
