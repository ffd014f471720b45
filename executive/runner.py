"""The runner: owns time, ticks the active skills, feeds outcomes to the statechart.

One control loop, no threads of its own (observers are served by the bus's workers). Each
tick the runner (1) handles a pending hard stop, preemption or exhausted time budget, (2)
checks for a hardware fault, (3) routes start failures held from the last tick, timeouts and
ended retry waits, (4) ticks every active skill and turns a ``Done`` into the chart event for
its outcome, (5) steps the backend by one period, (6) hands the tick to the observers. The
statechart (the library) decides what is entered and exited; :class:`ChartHooks` starts and
stops skills as it does. Cycle times are accounted by part (:mod:`executive.cycle`).

``preempt()`` and ``hard_stop()`` only set flags, so they are safe from signal handlers; the
loop acts on them at the next tick. ``step()`` single-steps (also while paused).
"""

from __future__ import annotations

import gc
import time
from collections.abc import Sequence
from typing import Any

from executive.activity import ActiveSkills, Visits
from executive.backend import Backend
from executive.blackboard import Blackboard
from executive.bus import ObserverBus
from executive.chart_hooks import ChartHooks
from executive.clock import SimClock, WallClock
from executive.compile import PREEMPT_EVENT, START_ERROR_EVENT, StateStartError
from executive.cycle import CycleMeter
from executive.ending import Ending, RunClosing
from executive.errors import RunError
from executive.load import CheckedMission
from executive.observers.base import RunInfo, RunResult, failure_outcomes
from executive.scheduling import checked_priority, paced_loop
from executive.session import ChartSession
from executive.skill import Done
from executive.telemetry import Record
from executive.timers import Timers
from executive.tree import ParallelNode, SkillNode, StateNode

MAX_RATE_HZ = 500.0
DEFAULT_TIME_BUDGET_S = 3600.0
"""Run time (simulated or wall) after which a run is ended through its recovery path, when the
mission's root sets no ``timeout_s``."""
_SKILLS, _BACKEND, _OBSERVERS, _PHYSICS = 1, 2, 3, 4  # parts of a cycle (executive.cycle.PARTS)
_now_ns = time.perf_counter_ns


class Runner:
    """Runs one checked mission on one backend.

    Args:
        mission: a :class:`CheckedMission` (from :func:`executive.load.load_mission`).
        backend: a started backend (:class:`executive.backend.Backend`).
        seed: recorded with the run (the backend was created with it).
        rate_hz: control rate; default the mission's ``robot.rate_hz``; at most 500 Hz.
        observers: receive every transition, tick, record and the result (through the bus).
        backend_name: for the record. info: extra :class:`RunInfo` fields (``version``, ...).
        paced: pace ticks on the wall clock (default: when the backend is realtime).
        time_budget_s: default the root's ``timeout_s``, else :data:`DEFAULT_TIME_BUDGET_S`.
        rt_priority: the loop's ``SCHED_FIFO`` priority on a paced run (:mod:`executive.scheduling`); 0: normal.
    """

    def __init__(self, mission: CheckedMission, backend: Backend, *, seed: int = 0,
                 rate_hz: float | None = None, observers: Sequence[Any] = (), backend_name: str = "",
                 info: dict[str, Any] | None = None, paced: bool | None = None,
                 time_budget_s: float | None = None, rt_priority: int = 0) -> None:
        self.mission, self.backend, self.seed = mission, backend, seed
        self.rt_priority = checked_priority(rt_priority)
        self.scheduling = "normal"  # how the loop thread was scheduled (executive.scheduling.paced_loop)
        self.rate_hz = float(rate_hz or mission.spec.robot.rate_hz)
        if not 0 < self.rate_hz <= MAX_RATE_HZ:
            raise RunError(f"rate_hz: expected a rate in (0, {MAX_RATE_HZ:g}] Hz, found {self.rate_hz:g}")
        self.period_s = 1.0 / self.rate_hz
        self.paced = backend.realtime if paced is None else paced
        self.clock: SimClock | WallClock = (WallClock if self.paced else SimClock)(self.period_s)
        self.time_budget_s = float(time_budget_s or mission.root.spec.timeout_s or DEFAULT_TIME_BUDGET_S)
        self.bus = ObserverBus(observers)
        self.backend_name = backend_name
        self.info = dict(info or {})
        self._backend_observe = getattr(backend, "observe", None)
        self.blackboard = Blackboard(mission.spec.blackboard, on_write=self._bb_written)
        self.timers, self.visits, self.meter = Timers(), Visits(), CycleMeter(self.period_s, self.active_states)
        self.skills = ActiveSkills(backend.robot, self.blackboard, mission.spec.limits, self.clock.now_s,
                                   self._log, self._publish, realtime=self.clock.realtime)
        self.skills.instantiate(list(mission.root.leaves()))
        hooks = ChartHooks(self.timers, self.skills, self.visits, self.clock.now_s, self._stop_failed)
        self.chart = ChartSession(mission, hooks, self.bus, lambda: (self.clock.ticks, self.clock.now_s()))
        self.compiled = self.chart.compiled
        self.ending = Ending(self.clock, self.time_budget_s)
        self.result: RunResult | None = None
        self.paused = False
        self._started = False
        self.wall_t0 = 0.0

    # -- public API --------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        return self.result is not None

    @property
    def tick_count(self) -> int:
        return self.clock.ticks

    def now_s(self) -> float:
        return self.clock.now_s()

    def active_states(self) -> tuple[str, ...]:
        """Readable paths of the active leaf states (document order)."""
        return self.chart.active_states()

    def start(self) -> None:
        """Enter the initial states (their skills start). Blocks only for skill ``start``s."""
        if self._started:
            raise RunError("the run has already started")
        self._started = True
        self.wall_t0 = time.time()
        getattr(self.backend, "begin_run", lambda paced: None)(self.paced)  # executive.backend.RunPreparation
        preload_skills(self.mission.root)
        # loading's objects out of the collector's reach: pauses ~3x shorter (bench_gc.py); undone at the end
        gc.collect()
        gc.freeze()
        self.bus.run_start(_run_info(self))
        for record in self.backend.static_telemetry():
            self.bus.record(record, 0, 0.0)
        self.clock.restart()  # run time 0 and the first deadline: now, not before the preparations
        self.chart.start()
        self._check_terminated()

    def abandon(self, reason: str) -> RunResult:
        """End a run that never started (e.g. a signal arrived while the backend started): the
        observers see it begin and end as preempted; no state is entered, nothing moves."""
        if self._started:
            raise RunError("the run has already started; preempt() it instead")
        self._started = True
        self.wall_t0 = time.time()
        self.bus.run_start(_run_info(self))
        self.ending.request_hard_stop(0)
        self._finish("preempted", reason=reason)
        assert self.result is not None
        return self.result

    def pause(self) -> None:
        """Freeze the loop in :meth:`run` (``step`` still works). A realtime robot is stopped."""
        self.paused = True
        if self.backend.realtime:
            self.backend.safe_stop()

    def resume(self) -> None:
        self.paused = False

    def preempt(self) -> None:
        """Ask for preemption: the ``preempt`` event at the next tick. Signal-safe."""
        self.ending.request_preempt(self.clock.ticks)

    def hard_stop(self) -> None:
        """Stop now: robot stopped at the next tick, skills stopped, run ends 'preempted'."""
        self.ending.request_hard_stop(self.clock.ticks)

    def step(self, n: int = 1, late_s: float = 0.0) -> bool:
        """Run ``n`` ticks (fewer if the run ends). Returns True while the run goes on.
        ``late_s``: how late the first tick starts on a paced run (for the deadline count)."""
        if not self._started:
            self.start()
        for _ in range(n):
            if self.result is not None:
                return False
            self.meter.begin(_now_ns(), int(late_s * 1e9))
            late_s = 0.0
            try:
                self._tick()
            except Exception as exc:  # backend or internal failure: stop the robot, end the run
                self._crash(exc)
            self.meter.end(_now_ns())
        return self.result is None

    def run(self, max_ticks: int | None = None) -> RunResult:
        """Run until the mission ends (or ``max_ticks``). Blocks; honours pause/preempt."""
        try:
            if not self._started:
                self.start()
            with paced_loop(self.clock.realtime, self.rt_priority, self.bus.thread_ids()) as self.scheduling:
                ticks = 0
                while self.result is None:
                    if self.paused and not self.ending.stop_requested:
                        time.sleep(0.01)
                        continue
                    late_s = self.clock.wait_next_tick() if self.clock.realtime else 0.0
                    self.step(late_s=late_s)
                    ticks += 1
                    if max_ticks is not None and ticks >= max_ticks and self.result is None:
                        self._finish("aborted", reason=f"stopped after max_ticks={max_ticks}", hard=True)
        except BaseException as exc:
            if self.result is None:
                self._crash(exc)
            if not isinstance(exc, Exception):
                raise
        assert self.result is not None
        return self.result

    # -- the tick ----------------------------------------------------------------------------
    def _tick(self) -> None:
        chart = self.chart
        action = None
        if self.ending.stop_requested or self.clock.now_s() >= self.time_budget_s:
            action = self.ending.action(chart.current_state, chart.can_preempt(), chart.can_succeed())
        if action is not None:
            if action.send_preempt:
                chart.send(PREEMPT_EVENT, ("preempted", action.reason))
            else:
                self._finish(action.outcome, reason=action.reason, hard=True)
                return
        fault = self.backend.fault()
        if fault:
            self._finish("fault", reason=fault, hard=True, fault=fault)
            return
        for node, exc in self.timers.take_start_errors():
            if node in self.skills:
                reason = f"{type(exc).__name__} in start(): {exc}"
                self.ending.record_failure(node.path_str, "failed", reason)
                chart.send(START_ERROR_EVENT, ("failed", reason),
                           error=StateStartError(self.compiled.ids[node], exc))
        for expiry in self.timers.due(self.clock.now_s()):
            if expiry.kind == "timeout":
                self.ending.record_failure(expiry.node.path_str, "timeout", expiry.reason)
                chart.send(self.compiled.outcome_events[(expiry.node, "timeout")], ("timeout", expiry.reason))
            else:
                chart.send(self.compiled.wait_done_events[expiry.node], ("retry", expiry.reason))
        for node in self.skills.active_nodes():
            if self.skills.ready(node):
                t0 = _now_ns()
                done = self.skills.tick(node)
                self.meter.add(_SKILLS, _now_ns() - t0)
                if done is not None:
                    self._finish_skill(node, done)
        if self.result is None and not self._check_terminated():
            t0 = _now_ns()
            self.backend.step(self.period_s)
            t1 = _now_ns()
            self.clock.advance()
            tick, t = self.clock.ticks, self.clock.now_s()
            self.bus.tick(tick, t)
            for record in self.backend.telemetry(tick):
                self.bus.record(record, tick, t)
            for record in self.meter.records():
                self.bus.record(record, tick, t)
            physics = getattr(self.backend, "last_physics_ns", 0)
            self.meter.add(_BACKEND, t1 - t0 - physics)
            self.meter.add(_PHYSICS, physics)
            self.meter.add(_OBSERVERS, _now_ns() - t1)

    def _finish_skill(self, node: SkillNode, done: Done) -> None:
        failures = node.skill_cls.failures if node.skill_cls is not None else ()
        if done.outcome == "failed" or done.outcome in failures:
            self.ending.record_failure(node.path_str, done.outcome, done.reason)
        self.chart.send(self.compiled.outcome_events[(node, done.outcome)], (done.outcome, done.reason))

    def _check_terminated(self) -> bool:
        outcome = self.chart.root_outcome()
        if outcome is None:
            return False
        self._finish(outcome, reason=self.chart.cause[1])
        return True

    # -- helpers -----------------------------------------------------------------------------
    def _publish(self, record: Record) -> None:
        if self._backend_observe is not None:
            self._backend_observe(record)
        self.bus.record(record, self.clock.ticks, self.clock.now_s())

    def _log(self, level: str, text: str, state: str) -> None:
        self.bus.log(level, text, state, self.clock.ticks, self.clock.now_s())

    def _bb_written(self, key: str, value: Any) -> None:
        self._log("debug", f"blackboard[{key}] = {_short(value)}", self.chart.current_state)

    def _stop_failed(self, node: StateNode, exc: Exception) -> None:
        """A skill's ``stop`` raised: stop must leave the robot safe, so do it for the skill."""
        self._log("error", f"{type(exc).__name__} in stop() of '{node.path_str}': {exc}; stopping the robot",
                  node.path_str)
        self.backend.safe_stop()

    def _crash(self, exc: BaseException) -> None:
        kind = "preempted" if isinstance(exc, KeyboardInterrupt) else "fault"
        reason = f"{type(exc).__name__}: {exc}"
        self._finish(kind, reason=reason, hard=True, fault=reason if kind == "fault" else None)

    def _finish(self, outcome: str, *, reason: str = "", hard: bool = False, fault: str | None = None) -> None:
        if self.result is not None:
            return
        closing = RunClosing(self.backend, self.skills, self._log)
        if hard:
            closing.stop_everything()
        now = self.clock.now_s()
        self.visits.close_all(now, outcome, reason)
        self.timers.clear()
        safety = closing.make_safe()
        summary = closing.summary()
        summary.update(self.meter.summary())
        summary["observer_drops"] = self.bus.dropped
        summary.update({"loop_scheduling": self.scheduling} if self.rt_priority and self.clock.realtime else {})
        for name, cpu_s in self.bus.cpu_s().items():
            summary[f"observer_cpu_s.{name}"] = cpu_s
        self.result = self.ending.result(outcome, reason, fault, safety, self.skills.refusals,
                                         self.clock.ticks, now, time.time() - self.wall_t0,
                                         self.visits.done, summary)
        self.bus.run_end(self.result)
        self.bus.close()
        gc.unfreeze()


def preload_skills(root: StateNode) -> None:
    """Each skill state's :meth:`~executive.skill.Skill.preload`, before anything moves. Blocks.
    Raises RunError naming the state when one cannot load what it needs."""
    for node in root.walk():
        if isinstance(node, SkillNode) and node.skill_cls is not None and node.params is not None:
            try:
                node.skill_cls.preload(node.params)
            except Exception as exc:
                raise RunError(f"state '{node.path_str}': skill '{node.skill_cls.name}' could not load "
                               f"what it needs: {type(exc).__name__}: {exc}") from exc


def _run_info(runner: Runner) -> RunInfo:
    """What the observers are told when ``runner`` starts."""
    compiled, mission = runner.compiled, runner.mission
    regions = [r.path_str for n in mission.root.walk() if isinstance(n, ParallelNode) for r in n.children.values()]
    settings = mission.backend_settings
    return RunInfo(mission.name, mission.file, runner.backend_name, runner.seed, runner.rate_hz,
                   tuple(compiled.lane_labels()), tuple(regions), runner.wall_t0, overrides=mission.overrides,
                   mission_sha256=mission.text_sha256,
                   backend_settings=settings.model_dump(mode="json") if settings is not None else {},
                   paced=runner.paced, time_budget_s=runner.time_budget_s,
                   **{"failure_outcomes": failure_outcomes(mission.root), **runner.info})


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 120 else text[:117] + "..."
