"""Real-time scheduling for the threads that must keep a controller's pace."""

from __future__ import annotations

import gc
import os
import sys


def make_current_thread_realtime(priority: int) -> str:
    """Give the calling thread SCHED_FIFO ``priority`` (1-99; 0 leaves it alone) and make
    the interpreter hand the GIL over every 0.5 ms. Returns what was done (needs root or
    CAP_SYS_NICE for the priority; without it the thread keeps normal scheduling)."""
    sys.setswitchinterval(0.0005)
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return "normal scheduling"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        return f"normal scheduling (SCHED_FIFO {priority} refused: {exc.strerror})"
    return f"SCHED_FIFO priority {priority}"


def make_current_thread_normal(nice: int = 0) -> None:
    """Back to normal scheduling (a child process inherits SCHED_FIFO), then ``nice``."""
    if hasattr(os, "sched_setscheduler"):
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass
    if nice:
        os.nice(nice)


def quiet_garbage_collector() -> None:
    """Move every object alive now out of the collector's reach (``gc.freeze``) and collect the
    young generations only every 50 000 allocations: a full collection of a process holding a
    physics world and compiled models stalls every thread for 10-80 ms, far beyond a 2 ms
    control period. Call once after start-up."""
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 100)
