"""Helper processes of the hardware layer (the UR link, the emulator's camera server, the sim's
render process) started so that a terminal's Ctrl-C cannot kill them while they start.

Ctrl-C signals the whole foreground process group. A helper spends its first 0.1-1 s starting
an interpreter and importing numpy, PyBullet or the RTDE code; a SIGINT then kills it with a
traceback on the shared terminal. So the parent starts it with SIGINT and SIGTERM blocked (the
mask survives ``exec``; the parent's own signals are delivered, not lost, when the mask is
restored) and the helper, once it has set its dispositions, unblocks them
(:func:`settle_helper_signals`). Only the parent decides what a signal means: it stops the
robot, then ends its helpers. (The executive's recorder process does the same with
``executive.spawning``; the layers do not import each other.) Standard library only.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

_SIGNALS = {signal.SIGINT, signal.SIGTERM}


@contextmanager
def signals_blocked(multiprocessing: bool = True) -> Iterator[None]:
    """Start helper processes inside this block (non-blocking itself). ``multiprocessing``: the
    helper is a ``multiprocessing`` process, whose resource tracker is started first (starting it
    unblocks these signals in the caller)."""
    if multiprocessing:
        from multiprocessing import resource_tracker

        resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def settle_helper_signals() -> None:
    """In a helper started inside :func:`signals_blocked`: SIGINT ignored (the parent decides),
    SIGTERM ends it (``Process.terminate``); then unblock both (a SIGINT that came meanwhile is
    dropped)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)
