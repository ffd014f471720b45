"""Read a run's recording back and summarise it (``chargehand inspect``).

Works from the ``.rrd`` alone: visited states and their durations are rebuilt from the
transition rows (each carries the active leaf states after it), the outcome and figures
from ``executive/result``, peak forces per state from ``plots/force_n`` when present.
"""

from __future__ import annotations

import json
import textwrap
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from executive.errors import ChargehandError
from executive.observers.rerun_recorder import read_rows

FORCE_ENTITY = "/plots/force_n"
CORRECTION_ENTITY = "/plots/insert/correction"
TIME_DECIMALS = 6   # s: exact at every rate up to 500 Hz, no float noise (0.31999999999999984)
FORCE_DECIMALS = 2  # N
#: ``executive/run`` fields that make up "what made this run", in print order.
PROVENANCE_KEYS = ("mission", "file", "mission_sha256", "version", "backend", "backend_settings", "seed",
                   "rate_hz", "overrides", "paced", "time_budget_s", "started_utc")


@dataclass
class PhaseSummary:
    """One stay in a leaf state: start/end on ``sim_time`` (s), how it ended, peak |F| (N)."""

    state: str
    start_s: float
    end_s: float
    outcome: str
    reason: str = ""
    peak_force_n: float | None = None
    peak_lateral_force_n: float | None = None
    corrections: int = 0
    same_as: str = ""  # a parallel sibling with the same span: its figures are not repeated

    @property
    def duration_s(self) -> float:
        """Time in the state (s), rounded to ``TIME_DECIMALS``."""
        return round(self.end_s - self.start_s, TIME_DECIMALS)


@dataclass
class RunSummary:
    """Everything ``inspect`` reports."""

    file: str
    mission: str = ""
    backend: str = ""
    seed: int | None = None
    outcome: str = ""
    exit_code: int | None = None
    failed_state: str = ""
    failure: str = ""
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    complete: bool = True
    phases: list[PhaseSummary] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``--json``: times in s and forces in N, rounded."""
        out = asdict(self)
        for p, phase in zip(out["phases"], self.phases, strict=True):
            p["duration_s"] = phase.duration_s
        return out


def _phases(transitions: list[dict[str, Any]]) -> list[PhaseSummary]:
    open_: dict[str, tuple[float, int]] = {}
    phases: list[PhaseSummary] = []
    for row in transitions:
        t = round(float(row.get("sim_time") or 0.0), TIME_DECIMALS)
        active = [a for a in str(row.get("active") or "").split("|") if a]
        for state in list(open_):
            if state not in active:
                _, index = open_.pop(state)
                ended_here = row.get("source") == state
                phases[index].end_s = t
                phases[index].outcome = str(row.get("outcome") or "") if ended_here else "stopped"
                phases[index].reason = str(row.get("reason") or "") if ended_here else ""
        for state in active:
            if state not in open_:
                open_[state] = (t, len(phases))
                phases.append(PhaseSummary(state, t, t, ""))
    return phases


def _mark_siblings(phases: list[PhaseSummary]) -> None:
    """A phase spanning exactly what an earlier parallel sibling spans (a watchdog next to the
    motion it guards) points to it instead of repeating its forces and corrections."""
    for i, phase in enumerate(phases):
        parent = phase.state.rpartition("/")[0]
        if not parent:
            continue
        for other in phases[:i]:
            if (other.state.rpartition("/")[0] == parent and not other.same_as
                    and (other.start_s, other.end_s) == (phase.start_s, phase.end_s)):
                phase.same_as = other.state
                phase.peak_force_n = phase.peak_lateral_force_n = None
                phase.corrections = 0
                break


def _provenance(info: dict[str, Any]) -> dict[str, Any]:
    """The ``executive/run`` row as "what made this run": settings parsed, overrides a list."""
    out = {k: info[k] for k in PROVENANCE_KEYS if k in info}
    overrides = out.get("overrides")
    out["overrides"] = [] if overrides is None else [overrides] if isinstance(overrides, str) else list(overrides)
    settings = out.get("backend_settings")
    if isinstance(settings, str):
        try:
            out["backend_settings"] = json.loads(settings)
        except ValueError:
            pass
    return out


def _rounded(value: Any) -> Any:
    return round(value, 4) if isinstance(value, float) else value


def summarize(path: str | Path) -> RunSummary:
    """Summarise the recording at ``path``. Raises ChargehandError if it is not a chargehand
    recording (no transitions)."""
    p = Path(path)
    if not p.is_file():
        raise ChargehandError(f"{path}: no such recording")
    try:
        transitions = read_rows(p, "/executive/transitions")
        results = read_rows(p, "/executive/result")
        runs = read_rows(p, "/executive/run", static=True)
    except Exception as exc:  # the reader raises plain exceptions on damaged files
        raise ChargehandError(f"{path}: cannot read recording: {exc}") from exc
    if not transitions:
        raise ChargehandError(f"{path}: expected a chargehand recording with /executive/transitions, found none")
    summary = RunSummary(str(p))
    if runs:
        info = runs[-1]
        summary.mission, summary.backend = str(info.get("mission", "")), str(info.get("backend", ""))
        summary.seed = int(info["seed"]) if info.get("seed") is not None else None
        summary.provenance = _provenance(info)
    summary.phases = _phases(transitions)
    if results:
        res = results[-1]
        summary.outcome = str(res.get("outcome", ""))
        summary.exit_code = int(res["exit_code"]) if res.get("exit_code") is not None else None
        summary.failed_state = str(res.get("failed_state") or "")
        summary.failure = str(res.get("failure") or "")
        summary.sim_time_s = round(float(res.get("sim_time_s") or 0.0), TIME_DECIMALS)
        summary.wall_time_s = round(float(res.get("wall_time_s") or 0.0), 3)
        skip = {"outcome", "exit_code", "failed_state", "failure", "sim_time_s", "wall_time_s",
                "tick", "sim_time", "log_time", "TextLog:text", "TextLog:level", "ticks", "preempted"}
        summary.figures = {k: _rounded(v) for k, v in res.items() if k not in skip}
    else:
        summary.complete = False
        summary.outcome = "unknown (the run did not finish writing)"
        times = [float(r.get("sim_time") or 0) for r in transitions]
        walls = [float(r.get("log_time") or 0) for r in transitions]
        summary.sim_time_s = round(max(times), TIME_DECIMALS) if times else 0.0
        summary.wall_time_s = round(max(walls) - min(walls), 3) if walls else 0.0
    if summary.phases and summary.phases[-1].end_s < summary.sim_time_s and summary.phases[-1].outcome == "":
        summary.phases[-1].end_s = summary.sim_time_s
    _forces(p, summary.phases)
    _corrections(p, summary.phases)
    _mark_siblings(summary.phases)
    return summary


def _in(phase: PhaseSummary, t: np.ndarray) -> np.ndarray:
    return (t >= phase.start_s) & (t <= phase.end_s)


def _forces(path: Path, phases: list[PhaseSummary]) -> None:
    rows = read_rows(path, FORCE_ENTITY)
    if not rows:
        return
    t = np.array([float(r.get("sim_time") or 0.0) for r in rows])
    f = np.array([list(r.get("Scalars:scalars") or [0.0, 0.0, 0.0])[:3] for r in rows], dtype=float)
    mag, lateral = np.linalg.norm(f, axis=1), np.linalg.norm(f[:, :2], axis=1)
    for phase in phases:
        mask = _in(phase, t)
        if mask.any():
            phase.peak_force_n = round(float(mag[mask].max()), FORCE_DECIMALS)
            phase.peak_lateral_force_n = round(float(lateral[mask].max()), FORCE_DECIMALS)


def _corrections(path: Path, phases: list[PhaseSummary]) -> None:
    rows = read_rows(path, CORRECTION_ENTITY)
    if not rows:
        return
    t = np.array([float(r.get("sim_time") or 0.0) for r in rows])
    for phase in phases:
        phase.corrections = int(_in(phase, t).sum())


def format_summary(s: RunSummary) -> str:
    """Human-readable table of a :class:`RunSummary`."""
    rtf = s.sim_time_s / s.wall_time_s if s.wall_time_s > 0 else float("nan")
    lines = [f"recording: {s.file}",
             f"mission: {s.mission or '?'} on {s.backend or '?'} (seed {s.seed})",
             f"outcome: {s.outcome}" + (f" (exit code {s.exit_code})" if s.exit_code is not None else ""),
             f"time: {s.sim_time_s:.3f} s simulated/run time, {s.wall_time_s:.3f} s wall ({rtf:.1f}x)"]
    if s.failed_state:
        lines.append(f"failing state: {s.failed_state} ({s.failure})")
    lines.extend(format_provenance(s.provenance))
    lines.append("")
    lines.append(f"{'state':40s} {'start s':>8s} {'dur s':>8s} {'peak|F| N':>9s} {'lat N':>7s} {'corr':>4s}  outcome")
    for ph in s.phases:
        why = f" - {ph.reason}" if ph.reason else ""
        if ph.same_as:
            lines.append(f"{ph.state[:40]:40s} {'(as ' + ph.same_as + ')':>39s}  {ph.outcome}{why}")
            continue
        pf = f"{ph.peak_force_n:9.1f}" if ph.peak_force_n is not None else f"{'-':>9s}"
        pl = f"{ph.peak_lateral_force_n:7.1f}" if ph.peak_lateral_force_n is not None else f"{'-':>7s}"
        lines.append(f"{ph.state[:40]:40s} {ph.start_s:8.3f} {ph.duration_s:8.3f} {pf} {pl} "
                     f"{ph.corrections:4d}  {ph.outcome}{why}")
    if s.figures:
        lines.append("")
        lines.extend(f"{k}: {v}" for k, v in s.figures.items())
    lines.extend(format_backend_settings(s.provenance))
    return "\n".join(lines)


def format_provenance(p: dict[str, Any]) -> list[str]:
    """The "what made this run" block (empty for recordings written before it was recorded);
    the backend's settings come last in the output (:func:`format_backend_settings`)."""
    if not p:
        return []
    lines = ["", "what made this run:",
             f"  mission file: {p.get('file', '?')} (sha256 {p.get('mission_sha256') or '?'})",
             f"  chargehand:   {p.get('version') or '?'}",
             f"  backend:      {p.get('backend', '?')} (settings at the end)",
             f"  seed {p.get('seed')}, rate {float(p.get('rate_hz') or 0):g} Hz, "
             f"{'paced by the wall clock' if p.get('paced') else 'not paced'}, "
             f"time budget {float(p.get('time_budget_s') or 0):g} s, started {p.get('started_utc', '?')}"]
    overrides = p.get("overrides") or []
    lines.append("  overrides:    " + ("none" if not overrides else overrides[0]))
    lines.extend(f"                {o}" for o in overrides[1:])
    return lines


def format_backend_settings(p: dict[str, Any], width: int = 100) -> list[str]:
    """The backend's settings as JSON wrapped to ``width`` columns ([] if not recorded)."""
    settings = p.get("backend_settings")
    if settings in (None, "", {}):
        return []
    text = json.dumps(settings, sort_keys=True) if isinstance(settings, dict) else str(settings)
    return ["", f"backend settings ({p.get('backend', '?')}):",
            *textwrap.wrap(text, width, initial_indent="  ", subsequent_indent="  ")]


@dataclass
class PhasePair:
    """One row of ``inspect --compare``: a state's stay in run A and in run B (None: absent).
    Durations in s, forces in N; ``ratio`` is duration B / duration A."""

    state: str
    a: PhaseSummary | None
    b: PhaseSummary | None

    @property
    def ratio(self) -> float | None:
        if self.a is None or self.b is None or self.a.duration_s <= 0:
            return None
        return round(self.b.duration_s / self.a.duration_s, 2)

    def to_dict(self) -> dict[str, Any]:
        def side(p: PhaseSummary | None) -> dict[str, Any] | None:
            return None if p is None else {"duration_s": p.duration_s, "outcome": p.outcome,
                                           "peak_force_n": p.peak_force_n, "same_as": p.same_as}
        return {"state": self.state, "a": side(self.a), "b": side(self.b), "ratio": self.ratio}


def pair_phases(a: list[PhaseSummary], b: list[PhaseSummary]) -> list[PhasePair]:
    """Align two runs' phases by state name in visit order (a state visited only in one run
    gets a row with the other side empty), as ``difflib`` aligns lines."""
    from difflib import SequenceMatcher

    rows: list[PhasePair] = []
    names_a, names_b = [p.state for p in a], [p.state for p in b]
    for op, i1, i2, j1, j2 in SequenceMatcher(None, names_a, names_b, autojunk=False).get_opcodes():
        if op == "equal":
            rows.extend(PhasePair(pa.state, pa, pb) for pa, pb in zip(a[i1:i2], b[j1:j2], strict=True))
        else:
            rows.extend(PhasePair(pa.state, pa, None) for pa in a[i1:i2])
            rows.extend(PhasePair(pb.state, None, pb) for pb in b[j1:j2])
    return rows


def provenance_differences(a: RunSummary, b: RunSummary) -> dict[str, tuple[Any, Any]]:
    """The "what made this run" fields that differ between two runs (``started_utc`` aside)."""
    keys = [k for k in PROVENANCE_KEYS if k != "started_utc"]
    return {k: (a.provenance.get(k), b.provenance.get(k)) for k in keys
            if a.provenance.get(k) != b.provenance.get(k)}


def compare_dict(a: RunSummary, b: RunSummary) -> dict[str, Any]:
    """``inspect --compare --json``: both runs' headline figures, differences, phase pairs."""
    def head(s: RunSummary) -> dict[str, Any]:
        return {"file": s.file, "outcome": s.outcome, "exit_code": s.exit_code, "failed_state": s.failed_state,
                "sim_time_s": s.sim_time_s, "wall_time_s": s.wall_time_s}
    return {"a": head(a), "b": head(b),
            "differences": {k: {"a": va, "b": vb} for k, (va, vb) in provenance_differences(a, b).items()},
            "phases": [row.to_dict() for row in pair_phases(a.phases, b.phases)]}


def format_compare(a: RunSummary, b: RunSummary) -> str:
    """Two runs side by side, phase by phase (durations in s, peak |F| in N)."""
    def dur(p: PhaseSummary | None) -> str:
        return "-" if p is None else "=" if p.same_as else f"{p.duration_s:.3f}"

    def force(p: PhaseSummary | None) -> str:
        return "-" if p is None or p.peak_force_n is None else f"{p.peak_force_n:.1f}"

    lines = [f"A: {a.file}: {a.outcome} (exit code {a.exit_code}), {a.sim_time_s:.3f} s"
             + (f", failing state {a.failed_state}" if a.failed_state else ""),
             f"B: {b.file}: {b.outcome} (exit code {b.exit_code}), {b.sim_time_s:.3f} s"
             + (f", failing state {b.failed_state}" if b.failed_state else "")]
    for key, (va, vb) in provenance_differences(a, b).items():
        lines.append(f"  {key}: A {va!r}, B {vb!r}")
    lines.append("")
    lines.append(f"{'state':32s} {'dur A s':>8s} {'dur B s':>8s} {'B/A':>5s} {'outcome A':>14s} {'outcome B':>14s} "
                 f"{'|F| A N':>8s} {'|F| B N':>8s}")
    for row in pair_phases(a.phases, b.phases):
        ratio = f"{row.ratio:.2f}" if row.ratio is not None else "-"
        lines.append(f"{row.state[:32]:32s} {dur(row.a):>8s} {dur(row.b):>8s} {ratio:>5s} "
                     f"{(row.a.outcome if row.a else '-')[:14]:>14s} {(row.b.outcome if row.b else '-')[:14]:>14s} "
                     f"{force(row.a):>8s} {force(row.b):>8s}")
    lines.append(f"{'total':32s} {a.sim_time_s:8.3f} {b.sim_time_s:8.3f}")
    return "\n".join(lines)
