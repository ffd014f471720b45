"""Timeouts, retry waits, attempts and deferred start failures of one run.

Pure bookkeeping on the run's clock (seconds), unit-tested without a statechart. The runner
asks :meth:`Timers.due` once per tick for what has expired and turns it into chart events.

Two rules worth knowing:

- **Attempts are counted per entry of the enclosing state.** A state entered afresh (not from
  its own retry wait) gets all its attempts again; entering its retry wait counts one more.
- **A failed** ``start()`` **is routed one tick later.** ``start`` runs inside a chart
  macrostep; routing its failure at once could chain failing starts without end inside one
  tick, deaf to preemption. :meth:`defer_start_error` holds the failure, and
  :meth:`take_start_errors` hands it over at the beginning of the next tick (failures that
  happen while those are being routed wait for the tick after).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

from executive.tree import StateNode


@dataclass(frozen=True)
class Expiry:
    """Something due now: a state's ``timeout_s`` ran out, or a retry wait ended."""

    kind: Literal["timeout", "retry"]
    node: StateNode
    reason: str


class Timers:
    """Deadlines, retry waits, attempts and deferred start errors. Never blocks."""

    def __init__(self) -> None:
        self._deadlines: dict[StateNode, float] = {}
        self._waits: dict[StateNode, float] = {}
        self._attempts: dict[StateNode, int] = {}
        self._start_errors: list[tuple[StateNode, BaseException]] = []

    # -- states ----------------------------------------------------------------------------
    def entered(self, node: StateNode, now_s: float, *, from_retry: bool) -> None:
        """``node`` was entered at ``now_s``; ``from_retry`` when its retry wait led back."""
        if node.spec.retry is not None and not from_retry:
            self._attempts[node] = 1  # a fresh entry, not a retry: all attempts again
        if node.spec.timeout_s is not None:
            self._deadlines[node] = now_s + node.spec.timeout_s

    def exited(self, node: StateNode) -> None:
        """``node`` was exited: its deadline no longer applies."""
        self._deadlines.pop(node, None)

    def attempt(self, node: StateNode) -> int:
        """1 on the first entry of ``node``, 2 on the first retry, ..."""
        return self._attempts.get(node, 1)

    def can_retry(self, node: StateNode) -> bool:
        """True when ``node`` (which has a retry policy) has attempts left."""
        retry = node.spec.retry
        return retry is not None and self.attempt(node) < retry.max_attempts

    # -- retry waits -----------------------------------------------------------------------
    def wait_entered(self, node: StateNode, now_s: float) -> None:
        """The retry wait of ``node`` was entered: one more attempt, due after ``delay_s``."""
        retry = node.spec.retry
        assert retry is not None, "only states with a retry policy have a retry wait"
        self._attempts[node] = self.attempt(node) + 1
        self._waits[node] = now_s + retry.delay_s

    def wait_exited(self, node: StateNode) -> None:
        self._waits.pop(node, None)

    # -- expiries --------------------------------------------------------------------------
    def due(self, now_s: float) -> Iterator[Expiry]:
        """Timeouts, then retry waits, due at ``now_s``, each reported once. Lazy: consume it
        while handling each expiry, so that one exited by an earlier expiry's transition (a
        parent timing out with its child) is not reported."""
        if self._deadlines:
            for node, deadline in list(self._deadlines.items()):
                if now_s >= deadline and self._deadlines.pop(node, None) is not None:
                    assert node.spec.timeout_s is not None
                    yield Expiry("timeout", node, f"timed out after {node.spec.timeout_s:g} s")
        if self._waits:
            for node, due in list(self._waits.items()):
                if now_s >= due and node in self._waits:
                    yield Expiry("retry", node, f"retrying (attempt {self.attempt(node)})")

    # -- start failures --------------------------------------------------------------------
    def defer_start_error(self, node: StateNode, exc: BaseException) -> None:
        """Hold a failure of ``node``'s ``start()`` for the next tick."""
        self._start_errors.append((node, exc))

    def take_start_errors(self) -> list[tuple[StateNode, BaseException]]:
        """The start failures held so far; later ones wait for the next call."""
        pending, self._start_errors = self._start_errors, []
        return pending

    def clear(self) -> None:
        """Forget everything (the run ended)."""
        self._deadlines.clear()
        self._waits.clear()
        self._start_errors.clear()
