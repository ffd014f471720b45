"""A campaign's progress on stderr: trials done of planned, successes so far, failures by
state, and the estimated time left.

On a terminal (stderr a TTY) it is a `tqdm` bar, redrawn in place; the per-trial lines the
campaign prints go above it (:meth:`Progress.write`). Anywhere else (a CI log, a pipe, a
file) it is plain lines, never carriage returns: one for the first trial that ends, then at
most one every :data:`LINE_EVERY_S`, and a last one when the campaign ends. stdout is never
written here except by :meth:`Progress.write`, so ``--json`` stays one JSON document.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Iterable
from typing import Any, TextIO

LINE_EVERY_S = 5.0
"""Without a terminal, at most one progress line this often (s of wall time)."""
SHOWN_STATES = 3
"""Failing states named in the bar or line (most frequent first); the rest are counted."""


def _failing_state(row: dict[str, Any]) -> str | None:
    """The state a finished row failed in (its outcome if none), or None if it succeeded."""
    if int(row.get("exit_code", 1)) == 0:
        return None
    return str(row.get("failed_state") or row.get("outcome") or "?")


def _duration(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``2 h 07 min``."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """Counts finished trials and shows them.

    Args:
        total: trials planned (those already in a resumed folder included).
        done: rows already finished before this run (a resumed folder's).
        stream: where progress goes (stderr).
        out: where :meth:`write` puts per-trial lines (stdout).
        bar: a tqdm bar (True), plain lines (False), or ``None``: a bar when ``stream`` is a TTY.
        line_every_s: without a bar, the least time between two progress lines (s).
    """

    def __init__(self, total: int, done: Iterable[dict[str, Any]] = (), stream: TextIO | None = None,
                 out: TextIO | None = None, bar: bool | None = None, line_every_s: float = LINE_EVERY_S) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.out = out if out is not None else sys.stdout
        self.total = total
        self.ok = 0
        self.failures: Counter[str] = Counter()
        self.before = 0
        for row in done:
            self._count(row)
            self.before += 1
        self.finished = self.before
        self.line_every_s = line_every_s
        self._t0 = time.monotonic()
        self._last_line = -float("inf")
        self._shown = self.before  # trials finished when the last line was printed
        self._bar: Any = None
        is_tty = bool(getattr(self.stream, "isatty", lambda: False)())
        if bar if bar is not None else is_tty:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=self.before, file=self.stream, unit="trial", dynamic_ncols=True,
                             smoothing=0.1, desc="campaign", leave=True)
            self._bar.set_postfix_str(self._counts(), refresh=True)

    def _count(self, row: dict[str, Any]) -> None:
        state = _failing_state(row)
        if state is None:
            self.ok += 1
        else:
            self.failures[state] += 1

    def _counts(self) -> str:
        """``5 ok, 3 failed (hold 2, push 1)``."""
        failed = sum(self.failures.values())
        text = f"{self.ok} ok, {failed} failed"
        if failed:
            shown = self.failures.most_common(SHOWN_STATES)
            parts = [f"{state} {n}" for state, n in shown]
            rest = failed - sum(n for _, n in shown)
            text += f" ({', '.join(parts)}{f', others {rest}' if rest else ''})"
        return text

    def eta_s(self) -> float | None:
        """Seconds left at this run's pace so far (None before its first trial ends)."""
        now_done = self.finished - self.before
        if now_done <= 0:
            return None
        return (time.monotonic() - self._t0) / now_done * max(0, self.total - self.finished)

    def line(self) -> str:
        """One plain progress line: ``campaign: 7/40 trials, 5 ok, 2 failed (hold 2), 4 s, ETA 19 s``."""
        eta = self.eta_s()
        return (f"campaign: {self.finished}/{self.total} trials, {self._counts()}, "
                f"{_duration(time.monotonic() - self._t0)} elapsed, ETA {'?' if eta is None else _duration(eta)}")

    def update(self, row: dict[str, Any]) -> None:
        """One trial finished with ``row`` (its outcome, exit code, failing state)."""
        self.finished += 1
        self._count(row)
        if self._bar is not None:
            self._bar.set_postfix_str(self._counts(), refresh=False)
            self._bar.update(1)
            return
        now = time.monotonic()
        if self.finished - self.before == 1 or now - self._last_line >= self.line_every_s:
            self._last_line, self._shown = now, self.finished
            print(self.line(), file=self.stream, flush=True)

    def write(self, text: str, stream: TextIO | None = None) -> None:
        """Print ``text`` (to :attr:`out` unless ``stream``) without breaking the bar."""
        target = stream if stream is not None else self.out
        if self._bar is not None:
            self._bar.write(text, file=target)
        else:
            print(text, file=target, flush=True)

    def close(self) -> None:
        """End the bar, or print the last line (when trials ended since the last one). Idempotent."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.finished > self._shown:
            print(self.line(), file=self.stream, flush=True)
        self._shown = self.finished
