"""The observer bus: how the control loop hands a run's events to its observers.

Nothing an observer does can stall the loop. Each observer gets its own bounded queue and a
worker thread that calls its hooks in order; the loop only appends to the queue. When a queue
is full, per-tick data (``on_tick``, ``on_record``) is dropped and counted, while the events a
reader needs (run start, transitions, log lines, run end) are always kept. An observer whose
hook raises is removed and the error goes to :mod:`logging`.

An observer with the class attribute ``inline = True`` is called on the control thread instead
(cheap in-process consumers such as test probes): it must never block.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from executive.observers.base import Observer, RunInfo, RunResult, TransitionInfo
from executive.telemetry import Record

log = logging.getLogger("chargehand.observers")

QUEUE_ROWS = 20_000
"""Per-tick items an observer's queue holds before new ones are dropped (at 500 Hz with ~10
records per tick: about 4 s of backlog)."""

_DATA = frozenset({"on_tick", "on_record"})


POLL_S = 0.02
"""How often a worker drains its queue when nothing wakes it (s): the control thread never
signals a worker for per-tick data, so handing over a record costs one ``deque.append``, and
the worker takes the records of ~10 ticks (at 500 Hz) in one go instead of waking per record."""


class _Worker:
    """One observer behind a bounded queue, served by its own daemon thread."""

    def __init__(self, observer: Any, queue_rows: int) -> None:
        self.observer = observer
        self.name = type(observer).__name__
        self._items: deque[tuple[str, tuple[Any, ...]]] = deque()
        self._limit = queue_rows
        self._cv = threading.Condition()
        self._closing = False
        self.dropped = 0
        self.cpu_s = 0.0
        """CPU time the observer's hooks took on this worker's thread so far (s)."""
        self.failed: str | None = None
        # an observer that batches (the recorder process) is told when a drain has ended
        self._after_drain = getattr(observer, "flush_batch", None)
        self._thread = threading.Thread(target=self._serve, name=f"observer-{self.name}", daemon=True)
        self._thread.start()

    def put(self, hook: str, args: tuple[Any, ...]) -> None:
        """Queue one call. Never blocks and takes no lock for per-tick data (``deque.append``
        is atomic); a full queue drops per-tick data, events (run start and end, transitions,
        log lines) are always kept and wake the worker."""
        if self.failed is not None:
            return
        if hook in _DATA:
            if len(self._items) >= self._limit:
                self.dropped += 1
                return
            self._items.append((hook, args))
            return
        self._items.append((hook, args))
        with self._cv:
            self._cv.notify()

    def _serve(self) -> None:
        items = self._items
        while True:
            with self._cv:
                if not items and not self._closing:
                    self._cv.wait(POLL_S)
                if not items:
                    if self._closing:
                        return
                    continue
            start = time.thread_time()
            while items:  # drain: the control thread may append meanwhile
                hook, args = items.popleft()
                if self.failed is not None:
                    continue
                try:
                    getattr(self.observer, hook)(*args)
                except Exception as exc:  # an observer must not take the robot down
                    self.failed = f"{type(exc).__name__} in {hook}: {exc}"
                    log.error("observer %s failed and was removed: %s", self.name, self.failed)
            if self._after_drain is not None and self.failed is None:
                try:
                    self._after_drain()
                except Exception as exc:
                    self.failed = f"{type(exc).__name__} in flush_batch: {exc}"
                    log.error("observer %s failed and was removed: %s", self.name, self.failed)
            self.cpu_s += time.thread_time() - start

    @property
    def native_id(self) -> int | None:
        """The worker thread's native id (None before it runs)."""
        return self._thread.native_id

    def close(self, deadline: float) -> bool:
        """Let the worker finish its queue; wait until ``deadline`` (monotonic s). True when it
        finished in time."""
        with self._cv:
            self._closing = True
            self._cv.notify()
        self._thread.join(max(0.0, deadline - time.monotonic()))
        return not self._thread.is_alive()


class ObserverBus:
    """Delivers a run's events to its observers without blocking the caller.

    Args:
        observers: objects with the :class:`~executive.observers.base.Observer` hooks.
        queue_rows: per-tick items each threaded observer may have pending.
    """

    def __init__(self, observers: Sequence[Any] = (), queue_rows: int = QUEUE_ROWS) -> None:
        self._inline = [o for o in observers if getattr(o, "inline", False)]
        self._workers = [_Worker(o, queue_rows) for o in observers if not getattr(o, "inline", False)]
        self._closed = False

    @property
    def dropped(self) -> int:
        """Per-tick items dropped so far because an observer could not keep up."""
        return sum(w.dropped for w in self._workers)

    def thread_ids(self) -> list[int]:
        """Native ids of the observers' worker threads (e.g. to schedule them)."""
        return [w.native_id for w in self._workers if w.native_id is not None]

    def cpu_s(self) -> dict[str, float]:
        """CPU time each threaded observer's hooks have taken so far, by class name (s)."""
        return {w.name: round(w.cpu_s, 3) for w in self._workers}

    def _emit(self, hook: str, *args: Any) -> None:
        for obs in list(self._inline):
            try:
                getattr(obs, hook)(*args)
            except Exception as exc:
                self._inline.remove(obs)
                log.error("observer %s failed in %s and was removed: %s: %s",
                          type(obs).__name__, hook, type(exc).__name__, exc)
        for worker in self._workers:
            worker.put(hook, args)

    def run_start(self, info: RunInfo) -> None:
        self._emit("on_run_start", info)

    def transition(self, transition: TransitionInfo) -> None:
        self._emit("on_transition", transition)

    def tick(self, tick: int, time_s: float) -> None:
        self._emit("on_tick", tick, time_s)

    def record(self, record: Record, tick: int, time_s: float) -> None:
        self._emit("on_record", record, tick, time_s)

    def log(self, level: str, text: str, state: str, tick: int, time_s: float) -> None:
        self._emit("on_log", level, text, state, tick, time_s)

    def run_end(self, result: RunResult) -> None:
        self._emit("on_run_end", result)

    def close(self, timeout_s: float = 10.0) -> list[str]:
        """Wait (at most ``timeout_s`` in all) for every observer to finish its queue. Returns
        the names of observers that did not finish in time or failed. Idempotent."""
        if self._closed:
            return []
        self._closed = True
        deadline = time.monotonic() + timeout_s
        late = []
        for worker in self._workers:
            if not worker.close(deadline):
                late.append(f"{worker.name} (still busy after {timeout_s:g} s)")
                log.warning("observer %s did not finish within %g s; not waiting for it", worker.name, timeout_s)
            elif worker.failed:
                late.append(f"{worker.name} ({worker.failed})")
        return late


__all__ = ["QUEUE_ROWS", "Observer", "ObserverBus"]
