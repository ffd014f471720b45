"""The pieces behind a campaign's folder, in-process: typed columns, the progress bar and its
plain fallback, the per-trial figures the worker adds, and the report's escaping."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from executive.campaign.figures import unit_of
from executive.campaign.progress import Progress
from executive.campaign.report import render
from executive.campaign.stats import CORRECTION_PATH, FORCE_PATH, TrialStats, phase_durations
from executive.campaign.table import column_kind, typed_columns, write_parquet
from executive.inspect import CORRECTION_ENTITY, FORCE_ENTITY
from executive.observers.base import Visit
from executive.telemetry import Scalars


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def _row(seed: int, code: int, state: str = "", failure: str = "") -> dict[str, object]:
    return {"seed": seed, "fault": "", "outcome": "succeeded" if code == 0 else "failed", "exit_code": code,
            "failed_state": state, "failure": failure, "safe": True, "sim_time_s": 1.5 + seed}


def test_csv_strings_and_fresh_values_become_the_same_typed_columns(tmp_path: Path):
    import pyarrow.parquet as pq

    columns = ["seed", "fault", "k.n", "outcome", "exit_code", "safe", "failure", "sim_time_s", "peak_force_n",
               "faults"]
    fresh = [{"seed": 3, "fault": "", "k.n": 2, "outcome": "failed", "exit_code": 1, "safe": False,
              "failure": "x > y", "sim_time_s": 4.25}]
    from_csv = [{"seed": "3", "fault": "", "k.n": "2", "outcome": "failed", "exit_code": "1", "safe": "False",
                 "failure": "x > y", "sim_time_s": "4.25", "peak_force_n": "", "faults": ""}]
    assert typed_columns(fresh, columns, ["k.n"]) == typed_columns(from_csv, columns, ["k.n"])
    assert column_kind("k.n", ["k.n"]) == "int64" and column_kind("phase.hold_s") == "float64"
    path = write_parquet(tmp_path / "t.parquet", fresh + from_csv, columns, ["k.n"], {"a": "b"})
    table = pq.read_table(path)
    assert [str(t) for t in table.schema.types] == ["int64", "string", "int64", "string", "int64", "bool", "string",
                                                     "double", "double", "string"]
    assert table.column("peak_force_n").null_count == 2 and table.column("fault").null_count == 2
    assert table.schema.metadata == {b"a": b"b"} and not list(tmp_path.glob(".*tmp"))


def test_a_float_column_of_text_is_kept_as_text(tmp_path: Path):
    import pyarrow.parquet as pq

    rows = [{"seed": 1, "note_mm": "n/a"}, {"seed": 2, "note_mm": ""}]
    assert typed_columns(rows, ["note_mm"]) == {"note_mm": ["n/a", None]}
    assert str(pq.read_table(write_parquet(tmp_path / "t.parquet", rows, ["seed", "note_mm"])).schema.types[1]) == \
        "string"


def test_plain_progress_lines_are_throttled_and_name_the_failing_states():
    err, out = io.StringIO(), io.StringIO()
    progress = Progress(5, [_row(0, 0)], stream=err, out=out, line_every_s=3600)
    for seed, (code, state) in enumerate([(1, "hold"), (1, "push"), (0, ""), (1, "hold")], start=1):
        progress.update(_row(seed, code, state))
        progress.write(f"seed {seed}")
    progress.close()
    progress.close()  # idempotent
    lines = err.getvalue().splitlines()
    # the first trial of this run, nothing more within the hour, then the end
    assert lines[0].startswith("campaign: 2/5 trials, 1 ok, 1 failed (hold 1), ")
    assert lines[1].startswith("campaign: 5/5 trials, 2 ok, 3 failed (hold 2, push 1), ") and len(lines) == 2
    assert "\r" not in err.getvalue() and out.getvalue().splitlines() == [f"seed {s}" for s in range(1, 5)]


def test_on_a_terminal_progress_is_a_tqdm_bar():
    err, out = _Tty(), io.StringIO()
    progress = Progress(4, stream=err, out=out)
    for seed, code in enumerate([0, 1, 1, 1]):
        progress.update(_row(seed, code, "hold"))
        progress.write(f"seed {seed}")
    assert progress.eta_s() == 0.0
    progress.close()
    text = err.getvalue()
    assert "\r" in text and "4/4" in text and "1 ok, 3 failed (hold 3)" in text
    assert out.getvalue().splitlines() == [f"seed {s}" for s in range(4)]


def test_many_failing_states_are_summed_beyond_the_first_three():
    progress = Progress(9, stream=io.StringIO(), out=io.StringIO())
    for seed, state in enumerate(["a", "a", "b", "c", "d", "e"]):
        progress.update(_row(seed, 1, state))
    assert "6 failed (a 2, b 1, c 1, others 2)" in progress.line()


def test_trial_stats_peaks_and_corrections():
    assert FORCE_ENTITY == "/" + FORCE_PATH and CORRECTION_ENTITY == "/" + CORRECTION_PATH
    stats = TrialStats()
    assert stats.figures() == {"corrections": 0}
    for f in ([3.0, 4.0, 0.0], [0.0, 1.0, -12.0], [np.nan, 0.0, 0.0]):
        stats.on_record(Scalars(FORCE_PATH, f), 0, 0.0)
    stats.on_record(Scalars(CORRECTION_PATH, [0.2, 0.0]), 0, 0.0)
    stats.on_record(Scalars("plots/torque_nm", [90.0, 0.0, 0.0]), 0, 0.0)
    assert stats.figures() == {"corrections": 1, "peak_force_n": round(float(np.hypot(1.0, 12.0)), 2),
                               "peak_lateral_force_n": 5.0}


def test_phase_durations_count_parallel_regions_once_and_add_reentries():
    visits = [Visit("approach", 0.0, 1.0, "succeeded"), Visit("touch/motion", 1.0, 3.0, "contact"),
              Visit("touch/watchdog", 1.0, 3.0, "preempted"), Visit("back_off", 3.0, 3.5, "failed"),
              Visit("back_off (retry wait)", 3.5, 3.7, "retry"), Visit("back_off", 3.7, 4.0, "succeeded"),
              Visit("recover", 4.0, 4.5, "succeeded")]
    assert phase_durations(visits, ["approach", "touch", "back_off", "hold"]) == {
        "phase.approach_s": 1.0, "phase.touch_s": 2.0, "phase.back_off_s": 1.0}


@pytest.mark.parametrize("key, unit", [("open_cover.touch.params.force_threshold_n", "N"),
                                       ("hold.params.duration_s", "s"), ("limits.max_tcp_speed_mps", "m/s"),
                                       ("x.params.count", None)])
def test_units_come_from_the_names(key: str, unit: str | None):
    assert unit_of(key) == unit


def test_the_report_escapes_every_string_from_the_trials(tmp_path: Path):
    hostile = "<script>alert('x')</script> & \"quoted\" <img src=x onerror=alert(1)>"
    rows = [_row(0, 0), {**_row(7, 1, "hold<b>", hostile), "fault": "f:<i>=1", "k<x>": "<v>"}]
    summary = {"asked": 2, "runs": 2, "succeeded": 1, "success_rate": 0.5, "wilson95": [0.0945, 0.9055],
               "failures_by_state": {"hold<b>": 1}, "failures_by_reason": {hostile: 1},
               "faults": {"f:<i>=1": {"trials": 1, "safe": 1, "succeeded": 0}}, "sim_time_s": {"p50": 1.5},
               "wall_time_s": 2.0}
    rrd = tmp_path / "rrd" / "m-seed0007-f.rrd"
    rrd.parent.mkdir()
    rrd.write_bytes(b"")
    page = render(tmp_path, summary, rows, [], {"mission": "<m>.yaml", "set": ["a=<1>"]}, ["k<x>"],
                  lambda r: rrd, title="<t>")
    for raw in ("<script", "<img", "<b>", "<i>", "<v>", "<m>", "<t>", "<1>", "<x>"):
        assert raw not in page, raw
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt; &amp; &quot;quoted&quot;" in page
    assert 'id="seed-7"' in page and 'id="seed-0"' not in page and 'href="rrd/m-seed0007-f.rrd"' in page
    assert "1 of 2 trials succeeded" in page and "9.4 % to 90.5 %" in page


def test_validate_does_not_import_the_figure_and_table_libraries():
    code = ("import sys; from executive.cli.main import main; main(['validate', 'missions/mock_demo.yaml']); "
            "print(sorted(m for m in ('matplotlib', 'pyarrow', 'tqdm') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[2])
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"


def test_publish_with_integer_draws_many_faults_and_no_rows(tmp_path: Path):
    from executive.campaign.report import publish
    from executive.campaign.results import ResultsDir

    empty = ResultsDir(tmp_path / "empty", {"mission": "m.yaml"}, ["k.count"], ["k.count"])
    page = publish(empty, {"asked": 3, "runs": 0, "succeeded": 0, "success_rate": 0.0, "wilson95": [0.0, 1.0]},
                   "m", lambda r: None).read_text()
    assert "0 of 0 trials succeeded" in page and "no figures" in page and "no trial failed" in page
    folder = ResultsDir(tmp_path / "c", {"mission": "m.yaml"}, ["k.count"], ["k.count"], ["a", "b"])
    for seed in range(30):
        code = int(seed % 3 == 0)
        folder.append({**_row(seed, code, "a" if code else "", "boom" if code else ""), "k.count": seed % 4,
                       "fault": f"fault_{seed % 5}", "peak_force_n": 10.0 + seed, "force_limit_n": 40.0,
                       "phase.a_s": 1.0})
    publish(folder, {"asked": 30, "runs": 30, "succeeded": 20, "success_rate": 2 / 3, "wilson95": [0.49, 0.81]},
            "m", lambda r: None)
    assert sorted(p.name for p in (tmp_path / "c" / "figures").glob("*.png")) == [
        "duration.png", "peak_force.png", "success_by_fault.png", "success_k_count.png"]
    page = (tmp_path / "c" / "report.html").read_text()
    assert page.count('id="seed-') == 10 and "not kept" in page


@pytest.mark.parametrize("n", [1, 40])
def test_success_figures_take_bins_where_every_trial_succeeded_or_failed(tmp_path: Path, n: int):
    from executive.campaign.figures import success_against, success_by_fault
    from executive.campaign.results import wilson_interval

    assert any(wilson_interval(k, k)[1] < 1.0 for k in range(1, 41))  # why the error bars are clamped
    xs = [i / n for i in range(n)] * 2
    ok = [True] * n + [False] * n
    assert success_against(tmp_path / "a.png", "k.x_s", xs[:n], ok[:n], False)
    assert success_against(tmp_path / "b.png", "k.x_s", xs, ok, False)
    success_by_fault(tmp_path / "c.png", ["f"] * n + [None] * n, ok)
    assert all((tmp_path / f"{c}.png").stat().st_size > 10_000 for c in "abc")
