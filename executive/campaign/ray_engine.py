"""``chargehand campaign --engine ray``: one Ray task per trial, on a local Ray instance or a
cluster (``--address``).

Each task calls the local engine's :func:`executive.campaign.worker.run_trial`, so a trial is
computed identically wherever it runs; rows come back as tasks finish and are booked by the
same callback as the local engine's (results folder, resuming, report). Stopping: on the
first signal no more tasks are submitted (at most twice the cluster's CPUs are in flight), the
running ones are preempted through their recovery paths and the queued ones end at once as not
run (a flag in a small Ray actor that each task polls, standing in for the local engine's
events); a second signal stops them hard.

Ray is an optional dependency (``pip install 'chargehand[ray]'``), imported only here and
only when the engine is chosen (:func:`require_ray` before anything runs). On a cluster every
node needs chargehand installed and the mission's files (and any recording folder) at the same
paths as the driver.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from executive.campaign.trials import Trial
from executive.campaign.worker import not_run
from executive.errors import ChargehandError

INSTALL_HINT = "pip install 'chargehand[ray]'"
POLL_S = 0.2
"""How often the driver collects finished tasks and a task polls the stop flag (s)."""


def require_ray() -> Any:
    """The ``ray`` module, or ChargehandError (exit 2) naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise ChargehandError(f"--engine ray: the 'ray' package is not installed; {INSTALL_HINT}") from None
    return ray


class _StopFlag:
    """The campaign's stop level (0 run, 1 preempt, 2 hard stop), held by one Ray actor."""

    def __init__(self) -> None:
        self.level = 0

    def set(self, level: int) -> None:
        self.level = max(self.level, level)

    def get(self) -> int:
        return self.level


class _RemoteEvent:
    """What :func:`executive.campaign.worker._watch` expects of an event (``is_set``, ``wait``),
    backed by the stop-flag actor: set when its level reaches ``level``. The actor is asked at
    most every :data:`POLL_S` (a stop reaches a task within that; a trial pays ~5 calls a second)."""

    def __init__(self, flag: Any, level: int) -> None:
        self._flag, self._level = flag, level
        self._asked_at = -1e9
        self._set = False

    def is_set(self) -> bool:
        import ray

        now = time.monotonic()
        if not self._set and now - self._asked_at >= POLL_S:
            self._asked_at = now
            try:
                self._set = bool(ray.get(self._flag.get.remote(), timeout=5.0) >= self._level)
            except Exception:  # the driver is gone: stop the run rather than run on unwatched
                self._set = True
        return self._set

    def wait(self, timeout: float) -> bool:
        time.sleep(timeout)
        return self.is_set()


def _trial_task(mission_path: str, overrides: list[Any], trial: Trial, rrd_path: str | None, cwd: str,
                flag: Any, expected_sha256: str | None = None) -> dict[str, Any]:
    """One trial in a Ray worker: the local engine's worker function, watched by ``flag``."""
    from executive.campaign import worker

    if os.path.isdir(cwd):
        os.chdir(cwd)  # relative paths in the mission resolve as on the driver
    worker._STOP = (_RemoteEvent(flag, 1), _RemoteEvent(flag, 2))
    try:
        return worker.run_trial(mission_path, overrides, trial, rrd_path, expected_sha256)
    finally:
        worker._STOP = None


def _init(ray: Any, address: str | None, jobs: int) -> None:
    """Connect to ``address`` or start a local instance of ``jobs`` CPUs, keeping the CLI's own
    SIGINT/SIGTERM handlers (Ray installs its own)."""
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "logging_level": "ERROR",
                              "configure_logging": True}
    try:
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(num_cpus=jobs, object_store_memory=100 * 1024 * 1024, **kwargs)
    except Exception as exc:
        raise ChargehandError(f"--engine ray: cannot start Ray{f' at --address {address}' if address else ''}: "
                              f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}") from None
    finally:
        for sig, handler in saved.items():
            if handler is not None:
                signal.signal(sig, handler)


def run_trials(mission_path: str, overrides: Sequence[Any], trials: Sequence[Trial],
               rrd_paths: Sequence[str | None], booked: Callable[[Trial, dict[str, Any], str | None], None],
               stop_level: Callable[[], int], *, address: str | None = None, jobs: int = 1,
               expected_sha256: str | None = None) -> list[dict[str, Any]]:
    """Run ``trials`` as Ray tasks and call ``booked(trial, row, rrd)`` for each as it ends.

    ``stop_level()`` says whether the user asked to stop (0 no, 1 preempt, 2 hard stop); it is
    polled every :data:`POLL_S`. Returns the rows in the order they ended. Blocks until every
    task has ended or was cancelled. A Ray instance this call started is shut down at the end;
    with ``address`` the driver only disconnects.
    """
    ray = require_ray()
    started_here = not ray.is_initialized()
    if started_here:
        _init(ray, address, jobs)
    rows: list[dict[str, Any]] = []
    try:
        flag = ray.remote(num_cpus=0)(_StopFlag).remote()
        task = ray.remote(num_cpus=1, max_retries=0)(_trial_task)
        cwd = os.getcwd()
        mission = os.path.abspath(mission_path)
        window = max(1, 2 * int(ray.cluster_resources().get("CPU", jobs)))
        queue = list(zip(trials, rrd_paths))
        queue.reverse()
        refs: dict[Any, tuple[Trial, str | None]] = {}
        pending: list[Any] = []
        level = 0
        while pending or (queue and level == 0):
            while queue and level == 0 and len(pending) < window:  # a bounded window: a stop needs no cancels
                t, rrd = queue.pop()
                ref = task.remote(mission, list(overrides), t, rrd, cwd, flag, expected_sha256)
                refs[ref] = (t, rrd)
                pending.append(ref)
            done, pending = ray.wait(pending, num_returns=len(pending), timeout=POLL_S)
            for ref in done:
                trial, rrd = refs.pop(ref)
                try:
                    row = ray.get(ref, timeout=60)
                except Exception as exc:  # a crashed task is a failed trial, with its reason
                    cause = getattr(exc, "cause", None) or exc
                    lines = str(cause).strip().splitlines()
                    row = {**not_run(trial, f"{type(cause).__name__}: {lines[-1] if lines else ''}"),
                           "outcome": "error", "exit_code": 4}
                rows.append(row)
                booked(trial, row, rrd)
            new = stop_level()
            if new > level:
                if level == 0:
                    print("chargehand: campaign interrupted; preempting the running trials", file=sys.stderr)
                level = new
                flag.set.remote(level)  # running tasks preempt (2: stop hard); queued ones return not_run
    finally:
        if started_here:
            ray.shutdown()
    return rows
