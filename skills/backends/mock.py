"""The ``mock`` backend: the kinematic robot of ``hardware.mock`` (no physics, no contact
unless a virtual wall is set). For dry runs of missions and for tests."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pydantic import Field

from executive import telemetry as tm
from executive.backend import ContactModel
from executive.mission import LimitsSpec
from executive.params import JointsRad, StrictModel, UnitVec3, Vec3M
from hardware.mock import DEFAULT_HOME_Q_RAD, MockRobot, VirtualWall
from hardware.safety import release_contact
from hardware.transforms import translation
from skills.backends.common import MAKE_SAFE_DT_S, RobotTelemetry, robot_model_records, safety_limits


class WallSettings(StrictModel):
    """A virtual wall: a plane that pushes back on the TCP with a linear spring."""

    point_m: Vec3M = Field(description="a point of the wall in base (m)")
    normal: UnitVec3 = Field(description="unit normal toward the free side")
    stiffness_npm: float = Field(20000.0, gt=0, description="spring rate (N/m)")


class MockSettings(StrictModel):
    """Settings of the kinematic mock robot (``robot.settings.mock``)."""

    home_q_rad: JointsRad = Field(
        DEFAULT_HOME_Q_RAD, description="initial joint angles (rad)")
    tcp_offset_m: float = Field(0.2, ge=0, le=0.5, description="TCP distance along flange z (m)")
    force_noise_n: float = Field(0.0, ge=0, le=10, description="std of the force noise (N)")
    torque_noise_nm: float = Field(0.0, ge=0, le=1, description="std of the torque noise (N m)")
    wall: WallSettings | None = Field(None, description="optional virtual wall")
    telemetry_every: int = Field(5, ge=1, le=1000, description="ticks between robot pose records")


class MockBackend:
    """Backend protocol over :class:`hardware.mock.MockRobot`."""

    realtime = False

    def __init__(self, settings: MockSettings, limits: LimitsSpec, seed: int) -> None:
        self.limits = safety_limits(limits)
        wall = settings.wall
        self.robot = MockRobot(
            self.limits, settings.home_q_rad, translation(z_m=settings.tcp_offset_m), seed=seed,
            wrench_noise_std=(settings.force_noise_n, settings.torque_noise_nm),
            wall=VirtualWall(wall.point_m, wall.normal, wall.stiffness_npm) if wall else None)
        self._telemetry = RobotTelemetry(settings.telemetry_every)

    def step(self, dt_s: float) -> None:
        self._telemetry.set_period(dt_s)
        self.robot.step(dt_s)

    def fault(self) -> str | None:
        return None

    def safe_stop(self) -> None:
        self.robot.stop()

    def make_safe(self, timeout_s: float) -> tuple[bool, str]:
        """Unlock a protective stop and back off a contact (blocks; steps the mock)."""
        return release_contact(self.robot, self.robot.step, dt_s=MAKE_SAFE_DT_S, timeout_s=timeout_s)

    def telemetry(self, tick: int) -> Sequence[tm.Record]:
        return self._telemetry.records(tick, self.robot.state())

    def static_telemetry(self) -> Sequence[tm.Record]:
        return robot_model_records(self.limits)

    def summary(self) -> dict[str, Any]:
        tcp = self.robot.state().tcp2base[:3, 3]
        return {"final_tcp_m": [round(float(v), 4) for v in tcp]}

    def close(self) -> None:
        """Nothing to release."""


class MockBackendFactory:
    """Entry point ``mock``."""

    name = "mock"
    settings_model = MockSettings

    @staticmethod
    def contact_model(settings: MockSettings) -> ContactModel | None:
        """The wall's spring, checked at the mock's 1 kHz "physics rate"; no wall, no contact."""
        if settings.wall is None:
            return None
        return ContactModel(settings.wall.stiffness_npm, MockRobot.PHYSICS_DT_S)

    def create(self, settings: MockSettings | None, limits: LimitsSpec, seed: int) -> MockBackend:
        return MockBackend(settings or MockSettings(), limits, seed)
