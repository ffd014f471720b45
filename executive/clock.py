"""Clocks the runner ticks against.

``SimClock`` is pure arithmetic (tick count x period), so a simulated run is deterministic and
runs as fast as the physics allows. ``WallClock`` paces ticks on the monotonic wall clock for
real robots; it sleeps, so ``wait_next_tick`` blocks for at most one period.
"""

from __future__ import annotations

import time


class SimClock:
    """Simulated time: ``now_s() == ticks * period_s``. Never blocks."""

    realtime = False

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self.ticks = 0

    def now_s(self) -> float:
        return self.ticks * self.period_s

    def advance(self) -> None:
        self.ticks += 1

    def wait_next_tick(self) -> float:
        """Nothing to wait for; returns the lateness (always 0 s)."""
        return 0.0

    def restart(self) -> None:
        """Nothing to do: simulated time starts at the first tick anyway."""


class WallClock:
    """Wall time since start, ticks paced at ``period_s``. ``wait_next_tick`` blocks."""

    realtime = True

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self.ticks = 0
        self._t0 = time.monotonic()
        self._skipped_s = 0.0

    def now_s(self) -> float:
        return time.monotonic() - self._t0

    def advance(self) -> None:
        self.ticks += 1

    def restart(self) -> None:
        """Start the run's time now, before the first tick (the runner calls it once its
        preparations, e.g. loading models, are done, so that they are not the first tick's
        lateness nor run time). No effect once a tick has run."""
        if self.ticks == 0:
            self._t0 = time.monotonic()
            self._skipped_s = 0.0

    def wait_next_tick(self) -> float:
        """Sleep until the next tick is due; returns how late it is (s, >= 0). After a stall
        longer than a period the schedule restarts from now (no burst of catch-up ticks)."""
        due = self._t0 + self._skipped_s + self.ticks * self.period_s
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
            return 0.0
        if -delay > self.period_s:
            self._skipped_s += -delay  # skip the missed ticks instead of running them back to back
        return -delay
