"""Read a run's recording back and summarise it (``chargehand inspect``).

Works from the ``.rrd`` alone: visited states and their durations are rebuilt from the
transition rows (each carries the active leaf states after it), the outcome and figures
from ``executive/result``, peak forces per state from ``plots/force_n`` when present.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from executive.errors import ChargehandError
from executive.observers.rerun_recorder import read_rows

FORCE_ENTITY = "/plots/force_n"
CORRECTION_ENTITY = "/plots/insert/correction"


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

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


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

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        for p, phase in zip(out["phases"], self.phases, strict=True):
            p["duration_s"] = phase.duration_s
        return out


def _phases(transitions: list[dict[str, Any]]) -> list[PhaseSummary]:
    open_: dict[str, tuple[float, int]] = {}
    phases: list[PhaseSummary] = []
    for row in transitions:
        t = float(row.get("sim_time") or 0.0)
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
    summary.phases = _phases(transitions)
    if results:
        res = results[-1]
        summary.outcome = str(res.get("outcome", ""))
        summary.exit_code = int(res["exit_code"]) if res.get("exit_code") is not None else None
        summary.failed_state = str(res.get("failed_state") or "")
        summary.failure = str(res.get("failure") or "")
        summary.sim_time_s = float(res.get("sim_time_s") or 0.0)
        summary.wall_time_s = float(res.get("wall_time_s") or 0.0)
        skip = {"outcome", "exit_code", "failed_state", "failure", "sim_time_s", "wall_time_s",
                "tick", "sim_time", "log_time", "TextLog:text", "TextLog:level", "ticks", "preempted"}
        summary.figures = {k: v for k, v in res.items() if k not in skip}
    else:
        summary.complete = False
        summary.outcome = "unknown (the run did not finish writing)"
        times = [float(r.get("sim_time") or 0) for r in transitions]
        walls = [float(r.get("log_time") or 0) for r in transitions]
        summary.sim_time_s = max(times) if times else 0.0
        summary.wall_time_s = max(walls) - min(walls) if walls else 0.0
    if summary.phases and summary.phases[-1].end_s < summary.sim_time_s and summary.phases[-1].outcome == "":
        summary.phases[-1].end_s = summary.sim_time_s
    _forces(p, summary.phases)
    _corrections(p, summary.phases)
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
            phase.peak_force_n = float(mag[mask].max())
            phase.peak_lateral_force_n = float(lateral[mask].max())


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
    lines.append("")
    lines.append(f"{'state':40s} {'start s':>8s} {'dur s':>8s} {'peak|F| N':>9s} {'lat N':>7s} {'corr':>4s}  outcome")
    for ph in s.phases:
        pf = f"{ph.peak_force_n:9.1f}" if ph.peak_force_n is not None else f"{'-':>9s}"
        pl = f"{ph.peak_lateral_force_n:7.1f}" if ph.peak_lateral_force_n is not None else f"{'-':>7s}"
        why = f" - {ph.reason}" if ph.reason else ""
        lines.append(f"{ph.state[:40]:40s} {ph.start_s:8.3f} {ph.duration_s:8.3f} {pf} {pl} "
                     f"{ph.corrections:4d}  {ph.outcome}{why}")
    if s.figures:
        lines.append("")
        lines.extend(f"{k}: {v}" for k, v in s.figures.items())
    return "\n".join(lines)
