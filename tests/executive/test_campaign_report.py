"""What a user looks at after ``chargehand campaign -o DIR``: trials.parquet beside trials.csv
(typed, the same rows, kept so across a resume), the figures, report.html (in a real browser
too), the progress lines on a non-terminal, and ``--json`` still one JSON document.

One campaign on the mock, run in two parts (seeds 0-2, then resumed to 0-5): a fault
(``skill_raises`` in ``hold`` after 0.3 s) and two randomized keys make both outcomes. Trials
whose drawn hold is shorter than 0.3 s succeed unless the drawn force limit is under the
sensor noise: seed 1 succeeds, seed 4 ends ``force_limit`` with a reason holding ``>``, the
others ``InjectedFault``.
"""

from __future__ import annotations

import csv
import json
import struct
from pathlib import Path
from typing import Any

import pytest

from executive.campaign.results import wilson_interval
from tests.executive.helpers import chargehand

pytestmark = pytest.mark.xdist_group("campaign_report")  # one worker runs the module's campaign once

FAULT = "skill_raises:state=hold,after_s=0.3"
ARGS = ("campaign", "missions/mock_demo.yaml", "--jobs", "2", "--faults", FAULT,
        "--randomize", "hold.params.duration_s=0.1:0.5", "--randomize", "hold.params.max_force_n=0.05:2")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("campaign") / "c"
    first = chargehand(*ARGS, "--seeds", "0:3", "-o", str(out))
    assert first.returncode == 1, first.stderr  # some trials fail
    first_csv, first_parquet = _csv(out), _parquet(out)
    second = chargehand(*ARGS, "--seeds", "0:6", "-o", str(out), "--json")
    assert second.returncode == 1, second.stderr
    return {"out": out, "first": first, "second": second, "first_csv": first_csv, "first_parquet": first_parquet}


def _csv(out: Path) -> list[dict[str, str]]:
    with (out / "trials.csv").open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _parquet(out: Path) -> Any:
    import pyarrow.parquet as pq

    return pq.read_table(out / "trials.parquet")


def _same(csv_rows: list[dict[str, str]], table: Any) -> None:
    """Every CSV cell equals its Parquet cell, read by the Parquet column's own type."""
    import pyarrow as pa

    assert table.column_names == list(csv_rows[0]) and table.num_rows == len(csv_rows)
    parquet_rows = table.to_pylist()
    for field in table.schema:
        for text, row in zip((r[field.name] for r in csv_rows), parquet_rows, strict=True):
            value = row[field.name]
            if text == "":
                assert value is None, (field.name, value)
            elif pa.types.is_floating(field.type):
                assert value == float(text), (field.name, text, value)
            elif pa.types.is_integer(field.type):
                assert value == int(text), (field.name, text, value)
            elif pa.types.is_boolean(field.type):
                assert value == (text == "True"), (field.name, text, value)
            else:
                assert value == text, (field.name, text, value)


def test_parquet_has_the_csv_rows_with_typed_columns(campaign: dict[str, Any]):
    import pyarrow as pa

    out = campaign["out"]
    assert len(campaign["first_csv"]) == 3
    _same(campaign["first_csv"], campaign["first_parquet"])
    rows, table = _csv(out), _parquet(out)
    assert sorted(int(r["seed"]) for r in rows) == list(range(6))  # resumed: 0-2 kept, 3-5 added
    _same(rows, table)
    types = {f.name: f.type for f in table.schema}
    assert types["seed"] == types["exit_code"] == types["corrections"] == pa.int64()
    assert types["safe"] == pa.bool_() and types["failure"] == types["failed_state"] == pa.string()
    for name in ("hold.params.duration_s", "hold.params.max_force_n", "sim_time_s", "peak_force_n",
                 "peak_lateral_force_n", "port_estimate_error_mm", "phase.approach_s", "phase.hold_s"):
        assert types[name] == pa.float64(), name
    data = table.to_pydict()
    assert all(v is None for v in data["port_estimate_error_mm"])  # the mock has no perception: nulls
    assert all(0 < v < 60 for v in data["peak_force_n"])  # the wall's contact, measured on the mock
    assert all(v > 0 for v in data["phase.approach_s"])
    assert json.loads(table.schema.metadata[b"chargehand.campaign"])["faults"] == [FAULT]


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR", path
    return struct.unpack(">II", head[16:24])


def test_figures_are_pngs_of_a_readable_size(campaign: dict[str, Any]):
    import cv2

    figures = campaign["out"] / "figures"
    names = sorted(p.name for p in figures.glob("*.png"))
    assert names == ["duration.png", "peak_force.png", "success_by_fault.png", "success_hold_params_duration_s.png",
                     "success_hold_params_max_force_n.png"]
    for name in names:
        width, height = _png_size(figures / name)
        assert 600 <= width <= 1600 and 300 <= height <= 1200, (name, width, height)
        image = cv2.imread(str(figures / name))
        assert image is not None and image.shape[:2] == (height, width)
        assert image.std() > 20, name  # drawn, not blank


def test_report_has_the_rate_the_failed_seeds_and_escapes_reasons(campaign: dict[str, Any]):
    out = campaign["out"]
    page = (out / "report.html").read_text(encoding="utf-8")
    rows = _csv(out)
    ok = sum(r["exit_code"] == "0" for r in rows)
    assert ok == 1 and {r["seed"] for r in rows if r["exit_code"] == "0"} == {"1"}
    low, high = wilson_interval(ok, 6)
    assert f"{ok} of 6 trials succeeded" in page and f"{100 * low:.1f} % to {100 * high:.1f} %" in page
    for r in rows:
        marker = f'id="seed-{r["seed"]}"'
        assert (marker in page) == (r["exit_code"] != "0"), r["seed"]
    force = next(r for r in rows if r["failure"].startswith("force_limit"))
    assert ">" in force["failure"] and force["failure"].replace(">", "&gt;") in page
    assert force["failure"] not in page  # the raw text, with its '>', never
    for r in (r for r in rows if r["exit_code"] != "0"):
        rrd = out / "rrd" / f"mock_demo-seed{int(r['seed']):04d}-skill_raises.rrd"
        assert rrd.exists() and f'href="rrd/{rrd.name}"' in page
        assert f"chargehand inspect {rrd.resolve()}" in page and f"rerun {rrd.resolve()}" in page
    assert page.count('src="data:image/png;base64,') == 5
    assert "http://" not in page and "https://" not in page and "<script" not in page.lower()
    for text in ("Failures by state", "Failures by reason", "Safe endings per fault", "Duration percentiles", FAULT):
        assert text in page


def test_progress_is_plain_lines_without_a_terminal_and_json_stays_json(campaign: dict[str, Any]):
    first, second = campaign["first"], campaign["second"]
    for proc in (first, second):
        assert "\r" not in proc.stderr and "\r" not in proc.stdout
    lines = [line for line in first.stderr.splitlines() if line.startswith("campaign: ")]
    assert lines and lines[-1].startswith("campaign: 3/3 trials, 1 ok, 2 failed (hold 2)"), first.stderr
    assert all(" ETA " in line for line in lines)
    assert first.stdout.count("seed ") >= 3 and "report.html" in first.stdout  # per-trial lines stay on stdout
    report = json.loads(second.stdout)  # the whole of stdout is the report
    assert report["runs"] == 6 and report["succeeded"] == 1
    last = [line for line in second.stderr.splitlines() if line.startswith("campaign: ")][-1]
    assert last.startswith("campaign: 6/6 trials, 1 ok, 5 failed (hold 5)"), second.stderr


def test_report_renders_in_headless_chromium(campaign: dict[str, Any], tmp_path: Path):
    """The page opened from disk in a real browser: every image decoded, something drawn."""
    from tests.viewer.screenshot import chromium

    browser = chromium()
    if browser is None:
        pytest.skip("no chromium on PATH (apt-get install chromium); CI has none")
    from tests.viewer.page_shot import page_screenshot

    shot = page_screenshot(browser, (campaign["out"] / "report.html").resolve().as_uri(), tmp_path / "report.png",
                           max_height=1600)  # the summary, the tables and the first figures
    assert shot.images == 5 and shot.images_loaded == 5, shot
    assert "1 of 6 trials succeeded" in shot.text
    import cv2
    import numpy as np

    image = cv2.imread(str(shot.png))
    assert image is not None and image.shape[:2] == (1600, 1280)
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    colours = len(np.unique(image.reshape(-1, 3) // 8, axis=0))
    assert gray.std() > 20 and colours > 100, (float(gray.std()), colours)
