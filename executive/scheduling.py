"""How the control loop's thread is scheduled on a run paced by the wall clock.

Two measures, both undone when the loop ends:

- Python's thread switch interval drops from 5 ms to :data:`REALTIME_SWITCH_INTERVAL_S`, so an
  observer's thread (the recorder) hands the interpreter back to the loop within 0.5 ms.
- With a real-time priority (``chargehand run --rt-priority N``), the loop's thread runs under
  Linux ``SCHED_FIFO`` at ``N`` (needs CAP_SYS_NICE; refused, it stays normal and the summary
  says so): no ordinary process on the machine preempts it. The observers' threads run one
  below it, since one the OS preempts while it holds the GIL would hold the loop up; threads a
  skill starts from the loop inherit the policy and set their own (``skills.common``);
  processes started before the loop (the sim's render process) stay normal.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from executive.errors import RunError

REALTIME_SWITCH_INTERVAL_S = 0.0005
"""Python's thread switch interval on a wall-clock run (default 5 ms): how long the loop may
wait for the GIL while an observer's thread (the recorder) holds it."""


def checked_priority(rt_priority: int) -> int:
    """``rt_priority`` if it is 0 (normal scheduling) or a ``SCHED_FIFO`` priority 1-99, else RunError."""
    if not 0 <= rt_priority <= 99:
        raise RunError(f"rt_priority: expected 0 (normal scheduling) to 99, found {rt_priority}")
    return rt_priority


@contextmanager
def paced_loop(paced: bool, rt_priority: int, observer_threads: Sequence[int]) -> Iterator[str]:
    """Schedule the calling thread as a paced control loop while the block runs (module
    docstring); yields how it is scheduled: ``"normal"``, ``"SCHED_FIFO <n>"`` or
    ``"normal (SCHED_FIFO <n> refused)"``. Does nothing when not ``paced``."""
    switch_s = sys.getswitchinterval()
    restore = None
    scheduling = "normal"
    if paced:
        sys.setswitchinterval(REALTIME_SWITCH_INTERVAL_S)
        if rt_priority:
            restore = fifo_thread(rt_priority)
            scheduling = f"SCHED_FIFO {rt_priority}" if restore else f"normal (SCHED_FIFO {rt_priority} refused)"
            for tid in observer_threads if restore else ():
                fifo_thread(max(1, rt_priority - 1), tid)
    try:
        yield scheduling
    finally:
        sys.setswitchinterval(switch_s)
        if restore is not None:
            os.sched_setscheduler(0, restore[0], restore[1])


def fifo_thread(priority: int, tid: int = 0) -> tuple[int, os.sched_param] | None:
    """Put a thread (native id ``tid``; 0: the calling one) under ``SCHED_FIFO`` at ``priority``;
    returns its old policy and parameters to restore, or None where that is refused or not
    supported (it stays normal)."""
    if not hasattr(os, "sched_setscheduler"):
        return None
    try:
        old = (os.sched_getscheduler(tid), os.sched_getparam(tid))
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except OSError:
        return None
    return old
