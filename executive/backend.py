"""What the runner needs from a backend (structural protocols; backends do not import this).

A backend factory is registered in the entry-point group ``chargehand.backends``. The runner
owns time: each control period it ticks the skills, then calls ``backend.step(dt_s)``, which
advances the simulation by ``dt_s`` (blocking for the physics work) or, for a real robot,
does nothing but exchange the newest state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from pydantic import BaseModel

from executive.mission import LimitsSpec
from executive.telemetry import Record


@runtime_checkable
class Backend(Protocol):
    """A running robot (simulated or real).

    Attributes:
        robot: the object skills receive as ``ctx.robot`` (``hardware.interface.Robot``).
        realtime: True when the robot runs on its own clock, so the runner paces ticks by the
            wall clock; False for a simulation the runner steps.
    """

    robot: Any
    realtime: bool

    def step(self, dt_s: float) -> None:
        """Advance by one control period of ``dt_s`` seconds. Blocks for the physics work."""

    def fault(self) -> str | None:
        """Text of a hardware fault that ends the run (exit code 4), else None. Non-blocking."""

    def safe_stop(self) -> None:
        """Stop the robot now (hard stop). Idempotent, must not raise."""

    def telemetry(self, tick: int) -> Sequence[Record]:
        """Records to stream at this tick (the backend decides its own decimation)."""

    def static_telemetry(self) -> Sequence[Record]:
        """Records to stream once at the start (robot model, scene)."""

    def summary(self) -> dict[str, Any]:
        """Figures for the end of the run (ground truth in simulation, e.g. insertion depth)."""

    def close(self) -> None:
        """Release the backend. Idempotent."""


class RecordObserver(Protocol):
    """Optional backend hook: a backend with ``observe(record)`` sees every record skills
    publish (a simulation compares estimates with its ground truth and reports the error in
    its next ``telemetry``). Skills still never see ground truth."""

    def observe(self, record: Record) -> None:
        """Called for each record a skill publishes. Non-blocking."""


class RunPreparation(Protocol):
    """Optional backend hook: a backend with ``begin_run(paced)`` is told, once before the
    first tick, whether the run is paced by the wall clock (``paced``: a real robot or
    ``--realtime``) or stepped as fast as possible. The simulated cell then renders its camera
    in a separate process, so that a frame never stalls the control loop. May block (before
    anything moves)."""

    def begin_run(self, paced: bool) -> None:
        """Prepare for a paced or an as-fast-as-possible run."""


@dataclass(frozen=True)
class ContactModel:
    """How a backend's tool meets the world, for the load-time guard checks.

    Attributes:
        stiffness_npm: the stiffest contact the tool can meet, N/m (the plug mount's spring
            in series with the environment).
        guard_period_s: how often the robot's own force guard (``stop_on_force_n``) and the
            force limit are checked, s (the physics step in simulation, the controller cycle
            on a real robot).
    """

    stiffness_npm: float
    guard_period_s: float


class BackendFactory(Protocol):
    """Entry-point object that builds a backend from validated settings."""

    name: str
    settings_model: type[BaseModel]

    def create(self, settings: BaseModel, limits: LimitsSpec, seed: int) -> Backend:
        """Build and connect. Raises the backend's own error on failure (never moves)."""

    # Optional: ``check_rate(settings, rate_hz) -> str | None`` says why the backend cannot run
    # at ``rate_hz`` (e.g. not a whole number of physics steps); the loader reports it.
    # Optional: ``contact_model(settings) -> ContactModel | None`` for the guard checks (None:
    # the backend cannot touch anything, e.g. a mock without a wall).
