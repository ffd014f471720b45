"""The observer protocol and the data it receives.

Observers subscribe to the runner (``Runner(..., observers=[...])``). Skills never call them:
they publish records through ``ctx.publish`` and the runner hands them on. Every hook has a
no-op default, so an observer overrides only what it needs. Hooks run in the control loop:
keep them cheap (the Rerun recorder spends ~40 us per row).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from executive.telemetry import Record
from executive.tree import SkillNode, StateNode


@dataclass(frozen=True)
class RunInfo:
    """What is known when a run starts.

    Attributes:
        mission: mission name; file: mission file; backend: backend name; seed: run seed.
        rate_hz: control rate. leaf_states: every state path a run can be in (for lanes).
        regions: paths of parallel regions (each gets its own lane).
        wall_start: wall-clock start, seconds since the epoch.
        overrides: the ``--set`` overrides applied (and ``--backend``, ``--rate-hz``, ...).
        mission_sha256: SHA-256 of the mission file's text.
        version: the chargehand version.
        backend_settings: the backend's validated settings, as plain data.
        paced: True when ticks are paced by the wall clock (a real robot, or ``--realtime``).
        time_budget_s: the run time after which the run is ended through its recovery path.
        failure_outcomes: per skill state path, the outcomes that mean its goal was not reached
            (the skill's ``failures``; ``failed`` always is one), from :func:`failure_outcomes`.
    """

    mission: str
    file: str
    backend: str
    seed: int
    rate_hz: float
    leaf_states: tuple[str, ...]
    regions: tuple[str, ...]
    wall_start: float
    overrides: tuple[str, ...] = ()
    mission_sha256: str = ""
    version: str = ""
    backend_settings: dict[str, Any] = field(default_factory=dict)
    paced: bool = False
    time_budget_s: float = 0.0
    failure_outcomes: dict[str, tuple[str, ...]] = field(default_factory=dict)


def failure_outcomes(root: StateNode) -> dict[str, tuple[str, ...]]:
    """``RunInfo.failure_outcomes`` of a checked state tree: each skill state's ``failures``."""
    return {n.path_str: tuple(n.skill_cls.failures) for n in root.walk()
            if isinstance(n, SkillNode) and n.skill_cls is not None and n.skill_cls.failures}


@dataclass(frozen=True)
class TransitionInfo:
    """One transition taken by the statechart.

    Attributes:
        source, target: readable state paths (``open_cover/touch``, ``failed``).
        event: the statechart event; outcome: the outcome that caused it ('' if none).
        reason: why (a skill's ``Done.reason``, an exception text, a timeout).
        time_s / tick: when, on the run's clock.
        active: readable paths of the active leaf states after the transition.
    """

    source: str
    target: str
    event: str
    outcome: str
    reason: str
    time_s: float
    tick: int
    active: tuple[str, ...]


@dataclass(frozen=True)
class Visit:
    """One stay in a leaf state: when it began and ended, and how it ended."""

    state: str
    start_s: float
    end_s: float
    outcome: str
    reason: str = ""


@dataclass
class RunResult:
    """How a run ended.

    Attributes:
        outcome: the root outcome reached ('succeeded', 'failed', ...), or 'preempted' /
            'fault' when the run was stopped hard.
        exit_code: 0 succeeded, 1 failure, 3 preempted, 4 hardware fault.
        preempted: a preemption was requested during the run.
        failed_state / failure: the last state that ended in a failure outcome, and why.
        ticks, sim_time_s, wall_time_s: how long it took.
        visits: every leaf state visited, in order.
        summary: backend figures (ground truth in simulation) and anything skills reported.
    """

    outcome: str
    exit_code: int
    preempted: bool = False
    fault: str | None = None
    failed_state: str | None = None
    failure: str = ""
    ticks: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    visits: list[Visit] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)


class Observer:
    """Base observer: every hook is a no-op.

    The runner delivers the hooks from a worker thread through a bounded queue
    (:mod:`executive.bus`), in order, never concurrently. Set ``inline = True`` on a cheap
    observer to have it called on the control thread instead (it must never block).
    """

    inline: bool = False

    def on_run_start(self, info: RunInfo) -> None:
        """Called once, before the first state is entered."""

    def on_transition(self, transition: TransitionInfo) -> None:
        """Called after each transition."""

    def on_tick(self, tick: int, time_s: float) -> None:
        """Called once per control period, after the skills ticked."""

    def on_record(self, record: Record, tick: int, time_s: float) -> None:
        """Called for each telemetry record (from skills or the backend)."""

    def on_log(self, level: str, text: str, state: str, tick: int, time_s: float) -> None:
        """Called for each log message of a skill or of the runner."""

    def on_run_end(self, result: RunResult) -> None:
        """Called once at the end, whatever happened (success, failure, exception, Ctrl-C)."""
