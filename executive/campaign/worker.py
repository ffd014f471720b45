"""One campaign trial in a worker process: load the mission with the trial's overrides and
fault, start the backend, arm the fault, run, record, close. Signals are the parent's: it
forwards Ctrl-C through two events (preempt, then hard stop)."""

from __future__ import annotations

import hashlib
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

from executive.campaign.stats import TrialStats, phase_durations, phase_names
from executive.campaign.trials import Trial
from executive.faults import FaultRun, apply_faults
from executive.registry import load_backends, load_skills
from executive.runner import Runner

_STOP: tuple[Any, Any] | None = None  # in a worker: (preempt, hard stop) events set by the parent


def init_worker(preempt: Any, hard: Any) -> None:
    """Workers leave signals to the parent, which forwards them through two events (so a
    terminal's Ctrl-C, sent to every process, preempts each run once, not twice)."""
    global _STOP
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    _STOP = (preempt, hard)


def _watch(runner: Runner, done: threading.Event) -> None:
    """Forward the parent's stop requests to ``runner`` until the run is ``done``."""
    if _STOP is None:
        return
    preempt, hard = _STOP
    while not done.is_set():
        if preempt.wait(0.1):
            runner.preempt()
            while not done.is_set():
                if hard.wait(0.1):
                    runner.hard_stop()
                    return
            return


def not_run(trial: Trial, reason: str) -> dict[str, Any]:
    """The row of a trial that did not run."""
    return {"seed": trial.seed, "fault": trial.fault, **dict(trial.values), "outcome": "not_run", "exit_code": 3,
            "failed_state": "", "failure": reason}


def mission_sha256(path: str) -> str:
    """The mission file's sha256 (hex): what a campaign's trials must all run."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def run_trial(mission_path: str, overrides: list[str | tuple[str, str]], trial: Trial,
              rrd_path: str | None, expected_sha256: str | None = None) -> dict[str, Any]:
    """Run ``trial`` once (in a worker process, or in-process from a test) and return its row:
    seed, fault, drawn values, outcome, exit code, failing state and reason, times and the
    backend's summary figures (the peak measured forces and the corrections from
    :class:`~executive.campaign.stats.TrialStats` when the backend reports none), the time in
    each top-level phase (s). Blocks for the run (seconds to minutes)."""
    from executive.fault_load import load_with_faults

    if _STOP is not None and _STOP[0].is_set():
        return not_run(trial, "interrupted")
    if expected_sha256 is not None:
        try:
            now = mission_sha256(mission_path)
        except OSError as exc:
            now = f"unreadable ({exc.strerror})"
        if now != expected_sha256:  # edited during the campaign, or another file on this node
            why = (f"the mission file {mission_path} is not the one the campaign checked (sha256 "
                   f"{expected_sha256[:12]}, now {now[:12]}): edited during the campaign? start a new one "
                   "(-o another folder)")
            return {**not_run(trial, why), "outcome": "error", "exit_code": 2}
    backends = load_backends()
    t_wall = time.time()
    t_cpu = time.process_time()
    mission, faults = load_with_faults(mission_path, [*overrides, *trial.overrides()],
                                       [trial.fault] if trial.fault else [], load_skills(), backends)
    name = mission.spec.robot.backend
    backend = backends.get(name)().create(mission.backend_settings, mission.spec.limits, trial.seed)
    recorder = None
    try:
        apply_faults(faults, FaultRun(backend, name, mission, trial.seed))
        stats = TrialStats()
        observers: list[Any] = [stats]
        if rrd_path:
            from executive.observers.rerun_recorder import RerunRecorder

            Path(rrd_path).parent.mkdir(parents=True, exist_ok=True)
            recorder = RerunRecorder(Path(rrd_path))
            observers.append(recorder)
        runner = Runner(mission, backend, seed=trial.seed, observers=observers, backend_name=name)
        done = threading.Event()
        watcher = threading.Thread(target=_watch, args=(runner, done), daemon=True)
        watcher.start()
        t_run = time.time()
        try:
            result = runner.run()
        finally:
            done.set()
            watcher.join(1.0)
        run_wall_s = time.time() - t_run
    finally:
        if recorder is not None:
            recorder.close()
        backend.close()
    figures = {k: v for k, v in result.summary.items() if isinstance(v, (int, float, str, bool))}
    return {"seed": trial.seed, "fault": trial.fault, **dict(trial.values), "outcome": result.outcome,
            "exit_code": int(result.exit_code), "failed_state": result.failed_state or "",
            "failure": result.failure if result.exit_code else "", "sim_time_s": round(result.sim_time_s, 3),
            "wall_time_s": round(time.time() - t_wall, 3), "run_wall_s": round(run_wall_s, 3),
            "cpu_time_s": round(time.process_time() - t_cpu, 3),
            "force_limit_n": float(mission.spec.limits.max_force_n), "started_at": round(t_wall, 3),
            "ended_at": round(time.time(), 3), "worker_pid": os.getpid(), **stats.figures(), **figures,
            **phase_durations(result.visits, phase_names(mission.root))}
