"""Cycle accounting: how long each control cycle took on the wall clock, by part, and how
often it missed its deadline.

A cycle is one tick of the runner: the executive's own work (preemption, timers, statechart
events), the active skills' ``tick`` calls, the backend's ``step`` (commands out, state in; in
simulation also the physics) and handing the tick to the observers. Times come from
``time.perf_counter_ns``. Percentiles are read from a fixed histogram (log-spaced bins from
1 us to 10 s, 2% wide), so the meter keeps no per-cycle list and runs of any length cost
the same memory.

A deadline is missed when a cycle ends after the next cycle was due: its start's lateness (on
a paced, wall-clock run) plus its length exceed the control period. On an unpaced simulation
the lateness is 0: a miss is a cycle longer than the period (the simulation could not have kept
real time at that rate).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from executive.telemetry import Scalars

PARTS = ("executive", "skills", "backend", "observers", "physics")
"""The parts a cycle is split into. ``backend`` is the command and state exchange; ``physics``
is the simulated robot, when a backend reports it as ``last_physics_ns``: the physics steps and
the simulated controller (what on a real arm runs on the robot's own controller)."""

_CYCLE_NAMES = ("total (us)", "executive (us)", "skills (us)", "backend (us)", "observers (us)", "physics (us)")
_DEADLINE_NAMES = ("worst overrun (us)", "deadline misses")
_BIN_RATIO = 1.02
_MIN_NS = 1_000
_BINS = int(math.log(1e10 / _MIN_NS) / math.log(_BIN_RATIO)) + 2


class CycleMeter:
    """Per-cycle timings of one run. ``begin`` / ``add`` / ``end`` cost about a microsecond.

    Args:
        period_s: the control period; a cycle over it misses its deadline when unpaced.
        states: the active leaf states, asked on a missed cycle only (misses by state), or None.
    """

    def __init__(self, period_s: float, states: Callable[[], Sequence[str]] | None = None) -> None:
        self._states = states
        self.misses_by_state: dict[str, int] = {}
        """Deadline misses by the leaf states active in the missed cycle."""
        self.period_ns = int(period_s * 1e9)
        self._hist = [0] * _BINS
        self._hist_control = [0] * _BINS  # the cycle without a simulation's physics steps
        self.max_control_ns = 0
        self._parts = [0] * len(PARTS)
        self.last_parts_ns = [0] * len(PARTS)
        self._sums = [0] * len(PARTS)
        self.last_total_ns = 0
        self.cycles = 0
        self.misses = 0
        self.worst_overrun_ns = 0
        self.misses_by_part = [0] * len(PARTS)
        """Deadline misses by the part that took most of the missed cycle (see :data:`PARTS`)."""
        self.misses_late = 0
        """Deadline misses of cycles that started later than any of their parts took (the loop woke
        late: the OS, another thread holding the GIL, or the previous cycle's overrun)."""
        self.missed = False
        """Whether the last cycle missed its deadline (the runner charges it to the active states)."""
        self.max_ns = 0
        self._t0 = 0
        self._late = 0
        self._log_ratio = math.log(_BIN_RATIO)

    def begin(self, now_ns: int, late_ns: int = 0) -> None:
        """A cycle starts at ``now_ns`` (``time.perf_counter_ns()``), ``late_ns`` after it was
        due (a paced run's clock lateness; 0 when unpaced)."""
        self._t0 = now_ns
        self._late = late_ns
        parts = self._parts
        parts[0] = parts[1] = parts[2] = parts[3] = parts[4] = 0

    def add(self, part: int, ns: int) -> None:
        """Charge ``ns`` to part index ``part`` (see :data:`PARTS`)."""
        self._parts[part] += ns

    def end(self, now_ns: int) -> None:
        """The cycle ended at ``now_ns``: it missed its deadline if its lateness plus its
        length exceed the control period."""
        total = now_ns - self._t0
        parts = self._parts
        parts[0] = max(0, total - parts[1] - parts[2] - parts[3] - parts[4])
        self.last_parts_ns[:] = parts
        sums = self._sums
        for i in range(5):
            sums[i] += parts[i]
        self.last_total_ns = total
        self.cycles += 1
        self.max_ns = max(self.max_ns, total)
        self._hist[self._bin(total)] += 1
        control = total - parts[4]
        self.max_control_ns = max(self.max_control_ns, control)
        self._hist_control[self._bin(control)] += 1
        over = self._late + total - self.period_ns
        self.missed = over > 0
        if over > 0:
            self.misses += 1
            self.worst_overrun_ns = max(self.worst_overrun_ns, over)
            for state in self._states() if self._states is not None else ():
                self.misses_by_state[state] = self.misses_by_state.get(state, 0) + 1
            biggest = max(parts)
            if self._late > biggest:
                self.misses_late += 1
            else:
                self.misses_by_part[parts.index(biggest)] += 1

    def _bin(self, ns: int) -> int:
        return 0 if ns <= _MIN_NS else min(_BINS - 1, int(math.log(ns / _MIN_NS) / self._log_ratio) + 1)

    def percentile_us(self, q: float, control: bool = False) -> float:
        """The ``q``-th percentile (0-100) of the cycle time, us (to the bin's 2%); with
        ``control``, of the cycle without a simulation's physics steps (the work a real robot's
        PC does: executive, skills, observers, command and state)."""
        if self.cycles == 0:
            return 0.0
        rank = q / 100.0 * self.cycles
        cum = np.cumsum(np.asarray(self._hist_control if control else self._hist))
        index = int(np.searchsorted(cum, max(1.0, rank)))
        upper_ns = _MIN_NS * _BIN_RATIO ** index
        return float(min(upper_ns, self.max_control_ns if control else self.max_ns) / 1000.0)

    def records(self) -> tuple[Scalars, Scalars]:
        """The last cycle as telemetry: ``plots/cycle/time_us`` (total and each part, us) and
        ``plots/cycle/deadline`` (worst overrun so far, us; misses so far)."""
        parts = self.last_parts_ns
        return (Scalars("plots/cycle/time_us", (self.last_total_ns / 1e3, parts[0] / 1e3, parts[1] / 1e3,
                                                parts[2] / 1e3, parts[3] / 1e3, parts[4] / 1e3), _CYCLE_NAMES),
                Scalars("plots/cycle/deadline", (self.worst_overrun_ns / 1e3, float(self.misses)), _DEADLINE_NAMES))

    def summary(self) -> dict[str, float | int]:
        """Figures for the run's result: p50/p99/max cycle (us), misses, worst overrun (us),
        the mean of each part (us), and the misses by the part that took most of each missed
        cycle (``deadline_misses_by_part.<part>``, parts with misses only; ``deadline_misses_late``:
        cycles whose late start outweighed every part) and by state
        (``deadline_misses_by_state.<path>``)."""
        n = max(1, self.cycles)
        means = {f"cycle_mean_{name}_us": round(total / n / 1000.0, 1) for name, total in zip(PARTS, self._sums)}
        return {"cycle_p50_us": round(self.percentile_us(50), 1), "cycle_p99_us": round(self.percentile_us(99), 1),
                "control_p50_us": round(self.percentile_us(50, control=True), 1),
                "control_p99_us": round(self.percentile_us(99, control=True), 1),
                "cycle_max_us": round(self.max_ns / 1000.0, 1), "deadline_misses": self.misses,
                "deadline_worst_overrun_us": round(self.worst_overrun_ns / 1000.0, 1), "cycles": self.cycles,
                **means, **{f"deadline_misses_by_part.{name}": n for name, n in zip(PARTS, self.misses_by_part) if n},
                "deadline_misses_late": self.misses_late,
                **{f"deadline_misses_by_state.{k}": n for k, n in sorted(self.misses_by_state.items())}}
