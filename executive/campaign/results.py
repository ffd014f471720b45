"""A campaign's results folder (``-o DIR``) and its report.

``DIR/campaign.json``: the configuration (mission, ``--set``, ``--randomize``, ``--faults``); a
rerun into the same folder must have the same one, and then skips the trials already in
``DIR/trials.csv`` (one row per finished trial, appended and flushed as each ends, so a campaign
killed mid-way loses at most the trials that were running). ``DIR/summary.json``: success rate
with its 95% Wilson interval, failures by state and by reason, duration percentiles, and per
fault the safe endings out of trials. ``DIR/rrd/``: the recording of every failed trial.
``DIR/trials.parquet``: the same rows as typed columns (:mod:`executive.campaign.table`),
rewritten from the whole table at most every :data:`PARQUET_EVERY_S` while trials end and
always with the summary, so it matches trials.csv at the end of every run, resumed or not.
"""

from __future__ import annotations

import csv
import json
import math
import re
import time
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from executive.campaign.stats import phase_column
from executive.campaign.table import write_parquet
from executive.errors import ChargehandError

CORE_COLUMNS = ("seed", "fault", "outcome", "exit_code", "safe", "failed_state", "failure", "sim_time_s",
                "wall_time_s", "run_wall_s", "cpu_time_s", "force_limit_n")
FIGURE_COLUMNS = ("peak_force_n", "peak_true_force_n", "peak_lateral_force_n", "corrections", "final_tip_depth_mm",
                  "max_insertion_depth_mm", "cover_angle_deg", "port_estimate_error_mm", "port_estimate_error_deg",
                  "tag_estimate_error_mm", "tag_estimate_error_deg", "faults")
"""Figures of the backend's summary kept in the CSV when present (the JSON report keeps all)."""
FINISHED = ("succeeded", "failed", "fault", "aborted", "error")
"""Outcomes of a trial that ran to its end (others, e.g. an interrupted one, run again)."""
PARQUET_EVERY_S = 5.0
"""While trials end, trials.parquet is rewritten at most this often (s of wall time)."""


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a success rate."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def is_safe(row: dict[str, Any]) -> bool:
    """A safe ending: the trial ran without a crash of the executive, ended with the plug out of
    the socket (when the backend reports it: ``final_tip_depth_mm`` < 0) and never pushed harder
    than the mission's force limit (the physical peak when the backend reports it)."""
    if row.get("outcome") not in FINISHED or row.get("outcome") == "error":
        return False
    depth = _num(row.get("final_tip_depth_mm"))
    if depth is not None and depth >= 0.0 and int(row.get("exit_code", 1)) != 0:
        return False
    peak = _num(row.get("peak_true_force_n"))
    peak = peak if peak is not None else _num(row.get("peak_force_n"))
    limit = _num(row.get("force_limit_n"))
    return not (peak is not None and limit is not None and peak > limit)


def _num(value: Any) -> float | None:
    if value is None or value == "":
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def percentiles(values: Sequence[float], qs: Iterable[int] = (50, 90, 99)) -> dict[str, float]:
    """Nearest-rank percentiles ``{"p50": ..., ...}`` of ``values`` (empty: {})."""
    data = sorted(values)
    if not data:
        return {}
    return {f"p{q}": round(data[min(len(data) - 1, max(0, math.ceil(q / 100 * len(data)) - 1))], 3) for q in qs}


def _reason_class(text: str) -> str:
    """A failure reason without its numbers, so that alike failures count together."""
    return re.sub(r"[-+]?\d+(\.\d+)?", "#", text)[:120]


def summarize(rows: Sequence[dict[str, Any]], asked: int) -> dict[str, Any]:
    """The report of finished ``rows`` (``asked``: trials planned)."""
    ok = sum(1 for r in rows if int(r["exit_code"]) == 0)
    low, high = wilson_interval(ok, len(rows))
    by_state: Counter[str] = Counter()
    by_reason: Counter[str] = Counter()
    for r in rows:
        if int(r["exit_code"]):
            by_state[str(r["failed_state"] or r["outcome"])] += 1
            by_reason[_reason_class(str(r["failure"] or r["outcome"]))] += 1
    per_fault: dict[str, dict[str, int]] = {}
    for r in rows:
        if r.get("fault"):
            entry = per_fault.setdefault(str(r["fault"]), {"trials": 0, "safe": 0, "succeeded": 0})
            entry["trials"] += 1
            entry["safe"] += int(bool(r.get("safe", is_safe(r))))
            entry["succeeded"] += int(int(r["exit_code"]) == 0)
    return {"asked": asked, "runs": len(rows), "succeeded": ok, "success_rate": ok / len(rows) if rows else 0.0,
            "wilson95": [low, high], "failures_by_state": dict(by_state.most_common()),
            "failures_by_reason": dict(by_reason.most_common()),
            "sim_time_s": percentiles([float(r["sim_time_s"]) for r in rows if _num(r.get("sim_time_s")) is not None]),
            "trial_wall_time_s": percentiles([float(r["wall_time_s"]) for r in rows
                                        if _num(r.get("wall_time_s")) is not None]),
            "faults": per_fault}


class ResultsDir:
    """``-o DIR``: the configuration, the rows written so far, the failed trials' recordings.

    Args:
        path: the folder (created).
        config: the campaign's configuration; a folder holding another one is refused.
        value_keys: the randomized keys (one CSV column each, after the core columns).
        integer_keys: those of ``value_keys`` drawn as integers (int64 in the Parquet file).
        phases: the mission's top-level states (one time column each, after the figures).
    """

    def __init__(self, path: str | Path, config: dict[str, Any], value_keys: Sequence[str],
                 integer_keys: Sequence[str] = (), phases: Sequence[str] = ()) -> None:
        self.path = Path(path)
        self.value_keys, self.integer_keys = list(value_keys), list(integer_keys)
        self.columns = [*CORE_COLUMNS[:2], *value_keys, *CORE_COLUMNS[2:], *FIGURE_COLUMNS,
                        *map(phase_column, phases)]
        self.config = config
        self._parquet_at = 0.0
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            (self.path / "rrd").mkdir(exist_ok=True)
        except OSError as exc:
            raise ChargehandError(f"-o {path}: cannot create the folder: {exc.strerror}") from None
        self.csv_path = self.path / "trials.csv"
        self.parquet_path = self.path / "trials.parquet"
        config_path = self.path / "campaign.json"
        if config_path.exists():
            try:
                old = json.loads(config_path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise ChargehandError(f"-o {path}: campaign.json is unreadable ({exc}); use another folder") from None
            if old != config:
                changed = sorted(k for k in set(old) | set(config) if old.get(k) != config.get(k))
                raise ChargehandError(f"-o {path}: holds a campaign with another configuration (differs in: "
                                      f"{', '.join(changed)}); use another folder to change it")
        else:
            config_path.write_text(json.dumps(config, indent=2) + "\n", encoding="utf-8")
        self.done = self._read()

    def _read(self) -> list[dict[str, Any]]:
        if not self.csv_path.exists():
            return []
        with self.csv_path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames and list(reader.fieldnames) != self.columns:
                raise ChargehandError(f"-o {self.path}: trials.csv has other columns than this campaign writes")
            rows = [dict(r) for r in reader if r.get("outcome") in FINISHED]
        for r in rows:
            r["seed"], r["exit_code"] = int(r["seed"]), int(r["exit_code"])
            r["safe"] = r.get("safe") == "True"
        return rows

    def finished_keys(self) -> set[tuple[int, str]]:
        """(seed, fault) of every trial already in the folder."""
        return {(int(r["seed"]), str(r["fault"])) for r in self.done}

    def rrd_path(self, mission: str, trial_name: str) -> Path:
        return self.path / "rrd" / f"{mission}-{trial_name}.rrd"

    def append(self, row: dict[str, Any]) -> None:
        """Write one finished row (flushed; the header first when the file is new)."""
        new = not self.csv_path.exists()
        with self.csv_path.open("a", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
            if new:
                writer.writeheader()
            writer.writerow(row)
            f.flush()
        self.done.append(row)
        if time.monotonic() - self._parquet_at >= PARQUET_EVERY_S:
            self.write_table()

    def write_table(self) -> Path:
        """Rewrite trials.parquet from every row so far (atomic; the configuration in its metadata)."""
        self._parquet_at = time.monotonic()
        meta = {"chargehand.campaign": json.dumps(self.config, sort_keys=True)}
        return write_parquet(self.parquet_path, self.done, self.columns, self.integer_keys, meta)

    def write_summary(self, report: dict[str, Any]) -> None:
        """summary.json (``report``) and trials.parquet from the whole table."""
        (self.path / "summary.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        self.write_table()
