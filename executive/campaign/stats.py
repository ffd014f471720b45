"""What a trial's row adds to the backend's figures, on every backend: the peak measured force
and lateral force, the insertion's corrections, and the time spent in each top-level phase.

:class:`TrialStats` is an inline observer (called on the control thread; a few float
operations per record). The entities it reads are those ``chargehand inspect`` reads from a
recording (:data:`executive.inspect.FORCE_ENTITY`, :data:`executive.inspect.CORRECTION_ENTITY`
without the leading slash; a test keeps them equal, without importing Rerun here).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from executive.observers.base import Observer, Visit
from executive.telemetry import Record, Scalars
from executive.tree import StateNode

FORCE_PATH = "plots/force_n"
"""The measured wrench's force part in the tool frame (Fx, Fy, Fz in N), each tick."""
CORRECTION_PATH = "plots/insert/correction"
"""One record per lateral correction of the insertion gate."""
PHASE_PREFIX = "phase."
PHASE_SUFFIX = "_s"


def phase_column(phase: str) -> str:
    """The trials.csv column of a top-level state's time: ``phase.open_cover_s``."""
    return f"{PHASE_PREFIX}{phase}{PHASE_SUFFIX}"


def phase_names(root: StateNode) -> list[str]:
    """The root's direct children (the mission's phases), in file order."""
    return list(root.children)


class TrialStats(Observer):
    """Peak |F| and peak lateral |F| (N) of the measured wrench, and the corrections counted.

    Attributes:
        peak_force_n: largest |F| seen, N (None before any wrench).
        peak_lateral_force_n: largest hypot(Fx, Fy), N (None before any wrench).
        corrections: records on :data:`CORRECTION_PATH`.
    """

    inline = True

    def __init__(self) -> None:
        self.peak_force_n: float | None = None
        self.peak_lateral_force_n: float | None = None
        self.corrections = 0

    def on_record(self, record: Record, tick: int, time_s: float) -> None:
        """Fold one record into the peaks or the count (never blocks)."""
        if not isinstance(record, Scalars):
            return
        if record.path == FORCE_PATH and len(record.values) >= 3:
            fx, fy, fz = (float(v) for v in record.values[:3])
            lateral = math.hypot(fx, fy)
            force = math.hypot(lateral, fz)
            if math.isfinite(force):
                self.peak_force_n = force if self.peak_force_n is None else max(self.peak_force_n, force)
                self.peak_lateral_force_n = (lateral if self.peak_lateral_force_n is None
                                             else max(self.peak_lateral_force_n, lateral))
        elif record.path == CORRECTION_PATH:
            self.corrections += 1

    def figures(self) -> dict[str, float | int]:
        """The row's fields: ``peak_force_n``, ``peak_lateral_force_n`` (N, 2 decimals, absent
        when no wrench was seen) and ``corrections``."""
        out: dict[str, float | int] = {"corrections": self.corrections}
        if self.peak_force_n is not None and self.peak_lateral_force_n is not None:
            out["peak_force_n"] = round(self.peak_force_n, 2)
            out["peak_lateral_force_n"] = round(self.peak_lateral_force_n, 2)
        return out


def phase_of(label: str) -> str:
    """The top-level state of a visit label (``open_cover/touch`` -> ``open_cover``;
    ``back_off (retry wait)`` -> ``back_off``)."""
    return label.split("/", 1)[0].split(" (", 1)[0]


def phase_durations(visits: Iterable[Visit], phases: Sequence[str]) -> dict[str, float]:
    """Seconds of run time spent in each of ``phases`` (one column each, see
    :func:`phase_column`): the union of its leaf visits, so parallel regions count once and
    re-entries add up. A phase never entered is absent (NaN in the table)."""
    spans: dict[str, list[tuple[float, float]]] = {}
    for v in visits:
        phase = phase_of(v.state)
        if phase in phases:
            spans.setdefault(phase, []).append((v.start_s, v.end_s))
    out: dict[str, float] = {}
    for phase, intervals in spans.items():
        total, end = 0.0, -math.inf
        for start, stop in sorted(intervals):
            if stop > end:
                total += stop - max(start, end)
                end = stop
        out[phase_column(phase)] = round(total, 4)
    return out
