"""Starting the executive's helper processes (the recorder) so that Ctrl-C does not hit them.

A terminal's Ctrl-C signals the whole foreground process group: a spawned child still starting
its interpreter would die of it with a traceback on the shared stderr. The child is started with
SIGINT and SIGTERM blocked (the mask survives ``exec``); it ignores both, then unblocks them,
which discards any that came meanwhile (:func:`settle_child_signals`). Blocking, rather than
ignoring, them in the parent for the ~10 ms of the start loses none of the parent's: they are
delivered when the mask is restored. Imports only the standard library.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from collections.abc import Callable
from typing import Any

_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def start_child(target: Callable[..., None], name: str) -> tuple[Any, Any]:
    """Spawn ``target(conn, parent_pid)`` in a new interpreter (``spawn``: the Rerun bindings'
    threads do not survive a fork), daemonic; returns (process, the parent's end of the pipe).
    Non-blocking (~10 ms)."""
    from multiprocessing import resource_tracker

    # the tracker process is started with the first spawn, and starting it unblocks these
    # signals in the caller: start it before blocking them (it protects itself the same way)
    resource_tracker.ensure_running()
    ctx = mp.get_context("spawn")
    conn, child_end = ctx.Pipe()
    proc = ctx.Process(target=target, name=name, daemon=True, args=(child_end, os.getpid()))
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        proc.start()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
    child_end.close()
    return proc, conn


def settle_child_signals() -> None:
    """In a child started by :func:`start_child`: ignore SIGINT and SIGTERM from now on (the
    run's process decides) and drop those that arrived while they were blocked."""
    for sig in _SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)
