"""The runner: owns time, ticks the active skills, feeds outcomes to the statechart.

One control loop, no threads: each tick the runner (1) handles a pending preemption or hard
stop, (2) checks for a hardware fault, (3) fires due timeouts and retry waits, (4) ticks every
active skill and turns a ``Done`` into the statechart event for its outcome, (5) steps the
backend by one period, (6) streams the tick to the observers. The statechart (the library)
decides what is entered and exited; the runner starts and stops skills in its callbacks.

``preempt()`` and ``hard_stop()`` only set flags, so they are safe from signal handlers; the
loop acts on them at the next tick. ``step()`` single-steps (also while paused).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from statemachine import StateChart

from executive.backend import Backend
from executive.blackboard import Blackboard
from executive.clock import SimClock, WallClock
from executive.compile import (
    PREEMPT_EVENT,
    StateStartError,
    compile_mission,
    outcome_event,
    state_uid,
    wait_uid,
)
from executive.errors import RunError, SkillContractError
from executive.load import CheckedMission
from executive.observers.base import Observer, RunInfo, RunResult, TransitionInfo, Visit
from executive.skill import FAILED, Done, Skill, SkillContext, _Running
from executive.telemetry import Record
from executive.tree import StateNode

MAX_RATE_HZ = 500.0
EXIT_CODES = {"succeeded": 0, "preempted": 3, "fault": 4}


@dataclass
class _Active:
    node: StateNode
    skill: Skill
    ctx: SkillContext
    start_s: float
    start_failed: bool = False


class _Listener:
    """Collects the transitions of one macrostep for the observers."""

    def __init__(self) -> None:
        self.taken: list[tuple[str, str, str]] = []

    def after_transition(self, event: Any, source: Any, target: Any) -> None:
        self.taken.append((str(event), source.id, target.id if target is not None else source.id))


class Runner:
    """Runs one checked mission on one backend.

    Args:
        mission: a :class:`CheckedMission` (from :func:`executive.load.load_mission`).
        backend: a started backend (:class:`executive.backend.Backend`).
        seed: recorded with the run (the backend was created with it).
        rate_hz: control rate; default the mission's ``robot.rate_hz``; at most 500 Hz.
        observers: receive every transition, tick, record and the result.
        backend_name: for the record.
    """

    def __init__(self, mission: CheckedMission, backend: Backend, *, seed: int = 0,
                 rate_hz: float | None = None, observers: Sequence[Observer] = (),
                 backend_name: str = "") -> None:
        self.mission = mission
        self.backend = backend
        self.seed = seed
        self.rate_hz = float(rate_hz or mission.spec.robot.rate_hz)
        if not 0 < self.rate_hz <= MAX_RATE_HZ:
            raise RunError(f"rate_hz: expected a rate in (0, {MAX_RATE_HZ:g}] Hz, found {self.rate_hz:g}")
        self.period_s = 1.0 / self.rate_hz
        self.clock: SimClock | WallClock = (WallClock if backend.realtime else SimClock)(self.period_s)
        self.observers = list(observers)
        self.backend_name = backend_name
        self._backend_observe = getattr(backend, "observe", None)
        self.blackboard = Blackboard(mission.spec.blackboard, on_write=self._bb_written)
        self.compiled = compile_mission(mission, self)
        self.labels = self.compiled.labels
        self._order = {chart_id: i for i, chart_id in enumerate(self.compiled.order)}
        self._leaf_ids = frozenset(set(self.compiled.waits) | set(self.compiled.finals) |
                                   {u for u, n in self.compiled.nodes.items() if n.kind == "skill"})
        self.skills: dict[str, Skill] = {}
        for uid, node in self.compiled.nodes.items():
            if node.kind == "skill":
                self.skills[uid] = node.skill_cls(node.params)
        self.sm: StateChart | None = None
        self.result: RunResult | None = None
        self.paused = False
        self._listener = _Listener()
        self._active: dict[str, _Active] = {}
        self._deadlines: dict[str, float] = {}
        self._wait_due: dict[str, float] = {}
        self._start_errors: list[tuple[str, BaseException]] = []
        self._attempts: dict[str, int] = {}
        self._visits_open: dict[str, tuple[float, str]] = {}
        self._visits: list[Visit] = []
        self._cause = ("", "")
        self._event = ""
        self._last_final: dict[str, str] = {}
        self._last_failure: tuple[str, str, str] | None = None
        self._preempt_requested = False
        self._preempt_sent = False
        self._hard_stop_requested = False
        self._current_state = ""
        self._wall_t0 = 0.0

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
        if self.sm is None:
            return ()
        order = self._order
        leaves = sorted((i for i in self.sm.configuration_values if i in self._leaf_ids), key=order.__getitem__)
        return tuple(self.labels[i] for i in leaves)

    def start(self) -> None:
        """Enter the initial states (their skills start). Blocks only for skill ``start``s."""
        if self.sm is not None:
            raise RunError("the run has already started")
        self._wall_t0 = time.time()
        info = RunInfo(self.mission.name, self.mission.file, self.backend_name, self.seed, self.rate_hz,
                       tuple(self._leaf_labels()), tuple(self._regions()), self._wall_t0)
        self._notify("on_run_start", info)
        for record in self.backend.static_telemetry():
            self._notify("on_record", record, 0, 0.0)
        self._cause = ("", "")
        self.sm = self.compiled.chart_cls(listeners=[self._listener])
        active = self.active_states()
        self._listener.taken.insert(0, ("__initial__", "", active[0] if active else ""))
        self._flush_transitions("__initial__")
        self._check_terminated()

    def pause(self) -> None:
        """Freeze the loop in :meth:`run` (``step`` still works). A realtime robot is stopped."""
        self.paused = True
        if self.backend.realtime:
            self.backend.safe_stop()

    def resume(self) -> None:
        self.paused = False

    def preempt(self) -> None:
        """Ask for preemption: the ``preempt`` event at the next tick. Signal-safe."""
        self._preempt_requested = True

    def hard_stop(self) -> None:
        """Stop now: robot stopped at the next tick, skills stopped, run ends 'preempted'."""
        self._hard_stop_requested = True

    def step(self, n: int = 1) -> bool:
        """Run ``n`` ticks (fewer if the run ends). Returns True while the run goes on."""
        if self.sm is None:
            self.start()
        for _ in range(n):
            if self.result is not None:
                return False
            try:
                self._tick()
            except Exception as exc:  # backend or internal failure: stop the robot, end the run
                self._crash(exc)
        return self.result is None

    def run(self, max_ticks: int | None = None) -> RunResult:
        """Run until the mission ends (or ``max_ticks``). Blocks; honours pause/preempt."""
        try:
            if self.sm is None:
                self.start()
            ticks = 0
            while self.result is None:
                if self.paused and not (self._hard_stop_requested or self._preempt_requested):
                    time.sleep(0.01)
                    continue
                if self.clock.realtime:
                    self.clock.wait_next_tick()
                self.step()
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
        assert self.sm is not None
        if self._hard_stop_requested:
            self._finish("preempted", reason="hard stop requested", hard=True)
            return
        if self._preempt_requested and not self._preempt_sent:
            self._preempt_sent = True
            if PREEMPT_EVENT in {e.id for e in self.sm.allowed_events}:
                self._send(PREEMPT_EVENT, ("preempted", "preemption requested"))
            else:
                self._finish("preempted", reason="preempted; the mission routes no recovery", hard=True)
                return
        fault = self.backend.fault()
        if fault:
            self._finish("fault", reason=fault, hard=True, fault=fault)
            return
        pending, self._start_errors = self._start_errors, []  # new ones wait for the next tick
        for uid, exc in pending:
            if uid in self._active:
                reason = f"{type(exc).__name__} in start(): {exc}"
                self._record_failure(self.compiled.nodes[uid].path_str, FAILED, reason)
                self._send("error.execution", (FAILED, reason), error=StateStartError(uid, exc))
        now = self.clock.now_s()
        if self._deadlines:
            for uid, deadline in list(self._deadlines.items()):
                if now >= deadline and self._deadlines.pop(uid, None) is not None:
                    node = self.compiled.nodes[uid]
                    reason = f"timed out after {node.spec.timeout_s:g} s"
                    self._record_failure(node.path_str, "timeout", reason)
                    self._send(outcome_event(uid, "timeout"), ("timeout", reason))
        if self._wait_due:
            for wuid, due in list(self._wait_due.items()):
                if now >= due and wuid in self._wait_due:
                    self._send(outcome_event(wuid, "done"), ("retry", "retrying"))
        for uid, act in list(self._active.items()):
            if uid not in self._active or act.start_failed:
                continue  # exited by an earlier event this tick, or its start() failed
            status = self._tick_skill(act)
            if status is not None:
                self._finish_skill(uid, act, status)
        if self.result is None and not self._check_terminated():
            self.backend.step(self.period_s)
            self.clock.advance()
            tick, t = self.clock.ticks, self.clock.now_s()
            for obs in self.observers:
                obs.on_tick(tick, t)
            for record in self.backend.telemetry(tick):
                self._notify("on_record", record, tick, t)

    def _tick_skill(self, act: _Active) -> Done | None:
        try:
            status = act.skill.tick(act.ctx)
        except Exception as exc:
            return Done(FAILED, f"{type(exc).__name__} in tick(): {exc}")
        if isinstance(status, _Running):
            return None
        if isinstance(status, Done):
            if status.outcome in act.skill.all_outcomes():
                return status
            return Done(FAILED, f"skill '{act.skill.name}' returned undeclared outcome "
                                f"'{status.outcome}'; declared: {', '.join(act.skill.all_outcomes())}")
        err = SkillContractError(f"skill '{act.skill.name}' tick() returned {status!r}; expected "
                                 "RUNNING or Done(outcome)")
        return Done(FAILED, str(err))

    def _finish_skill(self, uid: str, act: _Active, done: Done) -> None:
        skill = act.skill
        if done.outcome == FAILED or done.outcome in getattr(skill, "failures", ()):
            self._record_failure(act.node.path_str, done.outcome, done.reason)
        self._send(outcome_event(uid, done.outcome), (done.outcome, done.reason))

    def _send(self, event: str, cause: tuple[str, str], **kwargs: Any) -> None:
        assert self.sm is not None
        self._cause = cause
        self._event = event
        self.sm.send(event, **kwargs)
        self._flush_transitions(event)

    def _flush_transitions(self, event: str) -> None:
        if not self._listener.taken:
            return
        taken, self._listener.taken = self._listener.taken, []
        active = self.active_states()
        outcome, reason = self._cause
        t, tick = self.clock.now_s(), self.clock.ticks
        for ev, src, tgt in taken:
            info = TransitionInfo(self.labels.get(src, src), self.labels.get(tgt, tgt), ev,
                                  self._outcome_of(ev, src, outcome), reason, t, tick, active)
            self._notify("on_transition", info)
        self._current_state = active[0] if active else ""

    def _outcome_of(self, event: str, source: str, outcome: str) -> str:
        if event.startswith("done.state."):
            return self._last_final.get(event[len("done.state."):], "")
        if event == "__initial__":
            return ""
        return outcome

    def _check_terminated(self) -> bool:
        assert self.sm is not None
        if not self.sm.is_terminated:
            return False
        final = next((s.id for s in self.sm.configuration if s.final), "")
        outcome = self.compiled.finals.get(final, ("", final))[1]
        self._finish(outcome, reason=self._cause[1])
        return True

    # -- statechart hooks --------------------------------------------------------------------
    def entered(self, uid: str) -> None:
        now = self.clock.now_s()
        if uid in self.compiled.waits:
            node = self.compiled.waits[uid]
            nuid = state_uid(node)
            self._attempts[nuid] = self._attempts.get(nuid, 1) + 1
            assert node.spec.retry is not None
            self._wait_due[uid] = now + node.spec.retry.delay_s
            self._visits_open[uid] = (now, self.labels[uid])
            return
        node = self.compiled.nodes[uid]
        if node.spec.retry is not None and self._event != outcome_event(wait_uid(node), "done"):
            self._attempts[uid] = 1  # a fresh entry, not a retry: all attempts again
        if node.spec.timeout_s is not None:
            self._deadlines[uid] = now + node.spec.timeout_s
        if node.kind != "skill":
            return
        self._visits_open[uid] = (now, node.path_str)
        skill = self.skills[uid]
        ctx = self._context(node, uid)
        self._active[uid] = _Active(node, skill, ctx, now)
        try:
            skill.start(ctx)
        except Exception as exc:
            # Routed as ``error.execution`` at the next tick, not inside this macrostep: a chain
            # of failing starts must not spin without giving preemption a chance.
            self._active[uid].start_failed = True
            self._start_errors.append((uid, exc))

    def exited(self, uid: str) -> None:
        now = self.clock.now_s()
        self._deadlines.pop(uid, None)
        self._wait_due.pop(uid, None)
        if uid in self._visits_open:
            start, label = self._visits_open.pop(uid)
            self._visits.append(Visit(label, start, now, self._exit_outcome(uid), self._cause[1]))
        act = self._active.pop(uid, None)
        if act is None:
            return
        try:
            act.skill.stop(act.ctx)
        except Exception as exc:  # stop must leave the robot safe: do it for the skill
            self._log("error", f"{type(exc).__name__} in stop() of '{act.node.path_str}': {exc}; "
                               "stopping the robot", act.node.path_str)
            self.backend.safe_stop()

    def can_retry(self, uid: str) -> bool:
        node = self.compiled.nodes[uid]
        assert node.spec.retry is not None
        return self._attempts.get(uid, 1) < node.spec.retry.max_attempts

    def final_entered(self, chart_id: str) -> None:
        scope, outcome = self.compiled.finals[chart_id]
        if scope:
            parts = scope.split("/")
            self._last_final["s_" + "__".join(parts)] = outcome
            self._last_final["r_" + "__".join(parts)] = outcome

    def _exit_outcome(self, uid: str) -> str:
        event = self._event
        if event.startswith(uid + "."):
            return event[len(uid) + 1:]
        if event == PREEMPT_EVENT:
            return "preempted"
        if event == "error.execution":
            return FAILED
        return "stopped"

    # -- helpers -----------------------------------------------------------------------------
    def _context(self, node: StateNode, uid: str) -> SkillContext:
        cls = node.skill_cls
        view = self.blackboard.view(node.path_str, cls.blackboard_reads(node.params),
                                    cls.blackboard_writes(node.params))
        path = node.path_str
        return SkillContext(
            robot=self.backend.robot, blackboard=view, limits=self.mission.spec.limits,
            state_path=path, now_s=self.clock.now_s,
            log=lambda level, text: self._log(level, text, path),
            publish=lambda record: self._publish(record),
            attempt=self._attempts.get(uid, 1))

    def _publish(self, record: Record) -> None:
        if self._backend_observe is not None:
            self._backend_observe(record)
        self._notify("on_record", record, self.clock.ticks, self.clock.now_s())

    def _log(self, level: str, text: str, state: str) -> None:
        self._notify("on_log", level, text, state, self.clock.ticks, self.clock.now_s())

    def _bb_written(self, key: str, value: Any) -> None:
        text = f"blackboard[{key}] = {_short(value)}"
        self._notify("on_log", "debug", text, self._current_state, self.clock.ticks, self.clock.now_s())

    def _record_failure(self, path: str, outcome: str, reason: str) -> None:
        self._last_failure = (path, outcome, reason)

    def _notify(self, hook: str, *args: Any) -> None:
        for obs in list(self.observers):
            try:
                getattr(obs, hook)(*args)
            except Exception as exc:  # an observer must not take the robot down
                self.observers.remove(obs)
                print(f"chargehand: observer {type(obs).__name__} failed in {hook} and was "
                      f"removed: {type(exc).__name__}: {exc}")

    def _leaf_labels(self) -> list[str]:
        out = [self.labels[u] for u, n in self.compiled.nodes.items() if n.kind == "skill"]
        out += [self.labels[w] for w in self.compiled.waits]
        out += [self.labels[f] for f, (scope, _) in self.compiled.finals.items() if not scope]
        return out

    def _regions(self) -> list[str]:
        return [r.path_str for n in self.mission.root.walk() if n.kind == "parallel"
                for r in n.children.values()]

    def _stop_active(self) -> None:
        for uid in list(self._active):
            act = self._active.pop(uid)
            try:
                act.skill.stop(act.ctx)
            except Exception as exc:
                self._log("error", f"{type(exc).__name__} in stop(): {exc}", act.node.path_str)

    def _crash(self, exc: BaseException) -> None:
        kind = "preempted" if isinstance(exc, KeyboardInterrupt) else "fault"
        reason = f"{type(exc).__name__}: {exc}"
        self._finish(kind, reason=reason, hard=True, fault=reason if kind == "fault" else None)

    def _finish(self, outcome: str, *, reason: str = "", hard: bool = False,
                fault: str | None = None) -> None:
        if self.result is not None:
            return
        if hard:
            self.backend.safe_stop()
            self._stop_active()
            self.backend.safe_stop()
        now = self.clock.now_s()
        for uid, (start, label) in list(self._visits_open.items()):
            self._visits.append(Visit(label, start, now, outcome, reason))
        self._visits_open.clear()
        preempted = self._preempt_requested or self._hard_stop_requested or outcome == "preempted"
        if fault:
            code = EXIT_CODES["fault"]
        elif preempted:
            code = EXIT_CODES["preempted"]
        else:
            code = EXIT_CODES.get(outcome, 1)
        failed_state, failure = (None, "")
        if code not in (0, EXIT_CODES["preempted"]) and self._last_failure is not None:
            failed_state = self._last_failure[0]
            failure = f"{self._last_failure[1]}: {self._last_failure[2]}".rstrip(": ")
        summary: dict[str, Any] = {}
        try:
            summary = dict(self.backend.summary())
        except Exception as exc:
            summary = {"summary_error": f"{type(exc).__name__}: {exc}"}
        self.result = RunResult(outcome, code, preempted, fault, failed_state, failure or reason,
                                self.clock.ticks, now, time.time() - self._wall_t0, self._visits, summary)
        self._notify("on_run_end", self.result)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 120 else text[:117] + "..."
