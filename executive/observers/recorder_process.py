"""The Rerun recorder in a process of its own (what ``chargehand run`` uses).

In the run's process the recorder's Python work (building Arrow arrays for every row and
column) holds the interpreter's lock and takes it from the control thread: on this 2-core
machine the control thread lost about twice the recorder's own CPU to it. Here the run's
process only pickles the observer calls its bus worker drains (batches of up to
``BATCH_CALLS``, sent over a pipe once per drain) and a child process replays them into an
ordinary :class:`~executive.observers.rerun_recorder.RerunRecorder`: the same recording, the
same layout.

The child ignores SIGINT and SIGTERM from its start (:mod:`executive.spawning`): the run's
process decides (Ctrl-C runs the mission's recovery path, which is recorded, then the recording
is closed). When the run's process dies without closing it (killed), the child reads the end
of the pipe and closes the recording properly all the same. ``on_run_end`` only tells the child
to close (:meth:`finish`), so the run's process closes its backend while the child flushes;
:meth:`close` (the command calls it last) blocks until the child has written the file's footer
(bounded: ``CLOSE_TIMEOUT_S``).

Importing Rerun and the observers takes ~0.8 s here, so the console script starts the child
before it even imports the CLI (:mod:`executive.cli.early`; :meth:`RecorderProcess.start`
adopts it) and the command tells it what to open when it knows (:meth:`open`): the child is
ready by the time the backend has started.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
from pathlib import Path
from typing import Any

from executive.errors import ChargehandError
from executive.observers.base import Observer, RunInfo, RunResult, TransitionInfo
from executive.spawning import settle_child_signals, start_child
from executive.telemetry import Record

log = logging.getLogger("chargehand.recording")

BATCH_CALLS = 512
"""Observer calls pickled and sent in one message at most (a drain of ~20 ms at 500 Hz)."""
START_TIMEOUT_S = 60.0
"""Longest wait for the child to import Rerun and open its sinks (a loaded machine)."""
CLOSE_TIMEOUT_S = 30.0
"""The longest wait for the child to flush and close (its recorder's own flush gives up on a
dead viewer after 10 s). Rerun is imported by the child only: importing it here would cost
the run's process ~0.5-1 s at start."""
_EVENTS = frozenset({"on_run_start", "on_transition", "on_log", "on_run_end"})
_CLOSE = "close"


class RecorderProcess(Observer):
    """A :class:`RerunRecorder` (same arguments) run in a child process. Starting does not
    block; :meth:`wait_ready` blocks until the child has opened the recording (or raises
    RuntimeError with its reason). Hooks never block on the child for long: they append to a
    batch, sent by :meth:`flush_batch` (the bus worker calls it after each drain) or when an
    event (run start and end, a transition, a log line) arrives."""

    def __init__(self, rrd_path: str | Path | None = None, connect_url: str | None = None,
                 spawn: bool = False, recording_id: str | None = None, child: tuple[Any, Any] | None = None) -> None:
        """``child``: a process already started on :func:`serve` and the parent's end of its
        pipe (the console script starts one before importing the CLI), else one is started."""
        self.rrd_path: Path | None = None
        self.error: str | None = None
        """Why the recording is not complete (set by :meth:`close`), or None."""
        self._close_timeout_s = CLOSE_TIMEOUT_S
        self._proc, self._conn = child or start_child(serve, "chargehand-recorder")
        self._batch: list[tuple[str, tuple[Any, ...]]] = []
        self._ready = False
        self._opened = False
        self._finished = False
        self._closed = False
        self._lock = threading.RLock()  # the bus worker and the command may both send at the end
        self._broken: str | None = None
        if rrd_path is not None or connect_url or spawn:
            self.open(rrd_path, connect_url, spawn, recording_id)

    @classmethod
    def start(cls, child: tuple[Any, Any] | None = None) -> RecorderProcess:
        """A child that imports Rerun now (or ``child``, started earlier) and opens a recording
        when :meth:`open` says which. Non-blocking."""
        return cls(child=child)

    def open(self, rrd_path: str | Path | None = None, connect_url: str | None = None, spawn: bool = False,
             recording_id: str | None = None) -> None:
        """Tell the child what to record to (a file, a viewer's URL, a spawned viewer; the
        :class:`RerunRecorder` arguments). Non-blocking: :meth:`wait_ready` says whether it could."""
        self.rrd_path = Path(rrd_path) if rrd_path is not None else None
        self._opened = True
        try:
            self._conn.send(("open", str(self.rrd_path) if self.rrd_path else None, connect_url, spawn, recording_id))
        except (OSError, ValueError):  # the child is gone (killed): wait_ready says so, exit 2, nothing moved
            pass

    def wait_ready(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Block until the child has opened the recording. Raises ChargehandError (invalid
        input: the path is another run's, cannot be written beside) as the recorder raised it,
        RuntimeError with the reason for anything else or when it did not answer in time."""
        if self._ready:
            return
        if not self._opened:
            raise RuntimeError("nothing to record to: open() was not called")
        try:
            if not self._conn.poll(timeout_s):
                raise RuntimeError(f"the recorder process did not start within {timeout_s:g} s")
            kind, text = self._conn.recv()
        except (EOFError, OSError):
            kind, text = "error", f"the recorder process ended at start (exit code {self._proc.exitcode})"
        if kind != "ready":
            self._finished = self._closed = True
            self._proc.join(5.0)
            if kind == "input":
                raise ChargehandError(text)
            raise RuntimeError(text)
        self._ready = True

    # -- hooks (on the bus worker's thread) -----------------------------------------------------
    def on_run_start(self, info: RunInfo) -> None:
        self._add("on_run_start", (info,))

    def on_transition(self, transition: TransitionInfo) -> None:
        self._add("on_transition", (transition,))

    def on_tick(self, tick: int, time_s: float) -> None:
        self._add("on_tick", (tick, time_s))

    def on_log(self, level: str, text: str, state: str, tick: int, time_s: float) -> None:
        self._add("on_log", (level, text, state, tick, time_s))

    def on_record(self, record: Record, tick: int, time_s: float) -> None:
        self._add("on_record", (record, tick, time_s))

    def on_run_end(self, result: RunResult) -> None:
        self._add("on_run_end", (result,))
        self.finish()

    def _add(self, hook: str, args: tuple[Any, ...]) -> None:
        self._batch.append((hook, args))
        if hook in _EVENTS or len(self._batch) >= BATCH_CALLS:
            self.flush_batch()

    def flush_batch(self) -> None:
        """Send what was batched to the child (blocks only while the pipe is full)."""
        with self._lock:
            if not self._batch or self._finished:
                self._batch.clear()
                return
            batch, self._batch = self._batch, []
            try:
                self._conn.send(batch)
            except (OSError, ValueError) as exc:  # the child is gone: say so once, keep the run going
                if self._broken is None:
                    self._broken = f"the recorder process ended during the run ({type(exc).__name__}: {exc})"
                    log.error("recording: %s", self._broken)

    def finish(self) -> None:
        """Send the rest and tell the child to close the recording; does not wait (the run's
        process closes its backend meanwhile). :meth:`close` waits for the child's word.
        Idempotent."""
        with self._lock:
            if self._finished:
                return
            self.flush_batch()
            self._finished = True
            try:
                self._conn.send(_CLOSE)
            except (OSError, ValueError):
                self._broken = self._broken or "the recorder process ended before closing"

    def close(self) -> None:
        """:meth:`finish`, then wait for the child to have flushed and closed the recording
        (bounded: ``CLOSE_TIMEOUT_S``) and end it. Idempotent; blocks (a second caller waits for
        the first one to finish)."""
        self.finish()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self.error = self._wait_child(expect_reply=self._ready) or None

    def _wait_child(self, expect_reply: bool) -> str | None:
        """Once the child opened the recording, wait for its word on closing it (bounded), then
        end it; why the recording is not complete, or None."""
        status = self._broken
        try:
            if expect_reply:
                if self._conn.poll(self._close_timeout_s):
                    _, text = self._conn.recv()
                    status = text or status
                else:
                    status = f"the recorder process did not close the recording within {self._close_timeout_s:g} s"
        except (EOFError, OSError, ValueError):
            status = status or f"the recorder process ended before closing (exit code {self._proc.exitcode})"
        if not self._opened:  # told nothing to open: it has created nothing, it may still be importing
            self._proc.kill()
        self._proc.join(5.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(5.0)
        self._conn.close()
        return status


def serve(conn: Any, owner_pid: int | None = None) -> None:
    """The child process: import Rerun, wait for ``open`` (or ``close``), open the recording,
    replay every batch of observer calls into it, close it on ``close`` or when the pipe ends.
    Blocks for the run."""
    settle_child_signals()
    logging.basicConfig(level=logging.WARNING, format="chargehand: %(message)s", stream=sys.stderr)
    from executive.observers.rerun_recorder import RerunRecorder

    try:
        first = conn.recv()
    except (EOFError, OSError):
        return
    if first == _CLOSE or not isinstance(first, tuple) or first[0] != "open":
        return  # the command ended before it knew what to record (bad input)
    _, rrd_path, connect_url, spawn, recording_id = first
    try:
        recorder = RerunRecorder(rrd_path, connect_url=connect_url, spawn=spawn, recording_id=recording_id,
                                 owner_pid=owner_pid)
    except ChargehandError as exc:
        conn.send(("input", str(exc)))
        return
    except Exception as exc:
        conn.send(("error", str(exc) if isinstance(exc, OSError) else f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", ""))
    failed: str | None = None
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the run's process is gone: close the recording anyway
            break
        if msg == _CLOSE:
            break
        if failed is not None:
            continue
        for hook, args in msg:
            try:
                getattr(recorder, hook)(*args)
            except Exception as exc:  # like the bus: the observer is dropped, the run goes on
                failed = f"{type(exc).__name__} in {hook}: {exc}"
                log.error("observer RerunRecorder failed and was removed: %s", failed)
                break
    try:
        recorder.close()
    except Exception as exc:
        failed = failed or f"{type(exc).__name__} while closing: {exc}"
    try:
        conn.send(("closed", recorder.error or failed or ""))
    except (OSError, ValueError):
        pass
    # the recording is closed and its lock released: skip the interpreter's teardown (Rerun's
    # and pyarrow's, ~90 ms here) that the run's process would otherwise wait for
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
