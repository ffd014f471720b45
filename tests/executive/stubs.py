"""Stub skills and a stub backend for hand-ticked executive tests.

Every stub appends its lifecycle calls to ``JOURNAL`` as ``(event, state_path)`` so tests can
assert the exact order of start/tick/stop calls.
"""

from __future__ import annotations

from typing import Any

from executive.params import param
from executive.registry import Registry
from executive.skill import RUNNING, Done, Skill, SkillContext, SkillParams, Status

JOURNAL: list[tuple[str, str]] = []


class CountParams(SkillParams):
    n: int = param(1, ge=0, le=10000, doc="ticks before finishing")
    outcome: str = param("succeeded", doc="outcome to finish with")
    fail_attempts: int = param(0, ge=0, doc="attempts that end 'failed' before succeeding")
    key: str | None = param(None, doc="blackboard key to write the tick count to")


class Count(Skill[CountParams]):
    """Finish after n ticks with the given outcome."""

    name = "count"
    Params = CountParams
    outcomes = ("succeeded",)

    @classmethod
    def blackboard_writes(cls, params: CountParams) -> frozenset[str]:  # type: ignore[override]
        return frozenset([params.key]) if params.key else frozenset()

    def start(self, ctx: SkillContext) -> None:
        JOURNAL.append(("start", ctx.state_path))
        self.i = 0

    def tick(self, ctx: SkillContext) -> Status:
        JOURNAL.append(("tick", ctx.state_path))
        self.i += 1
        if self.i < self.params.n:
            return RUNNING
        if self.params.key:
            ctx.blackboard[self.params.key] = self.i
        if ctx.attempt <= self.params.fail_attempts:
            return Done("failed", f"planned failure on attempt {ctx.attempt}")
        return Done(self.params.outcome, f"after {self.i} ticks")

    def stop(self, ctx: SkillContext) -> None:
        JOURNAL.append(("stop", ctx.state_path))


class Choose(Count):
    """Like count, with a second outcome 'other'."""

    name = "choose"
    outcomes = ("succeeded", "other")


class Forever(Skill):  # type: ignore[type-arg]
    """Never finishes."""

    name = "forever"
    outcomes = ("succeeded",)

    def start(self, ctx: SkillContext) -> None:
        JOURNAL.append(("start", ctx.state_path))

    def tick(self, ctx: SkillContext) -> Status:
        return RUNNING

    def stop(self, ctx: SkillContext) -> None:
        JOURNAL.append(("stop", ctx.state_path))


class BoomParams(SkillParams):
    where: str = param("tick", doc="start or tick")


class Boom(Skill[BoomParams]):
    """Raise an exception in start or tick."""

    name = "boom"
    Params = BoomParams
    outcomes = ("succeeded",)

    def start(self, ctx: SkillContext) -> None:
        JOURNAL.append(("start", ctx.state_path))
        if self.params.where == "start":
            raise RuntimeError("boom in start")

    def tick(self, ctx: SkillContext) -> Status:
        raise ValueError("boom in tick")

    def stop(self, ctx: SkillContext) -> None:
        JOURNAL.append(("stop", ctx.state_path))


class ReaderParams(SkillParams):
    key: str = param("x", doc="key to read")


class Reader(Skill[ReaderParams]):
    """Read a blackboard key and finish."""

    name = "reader"
    Params = ReaderParams
    outcomes = ("succeeded",)

    @classmethod
    def blackboard_reads(cls, params: ReaderParams) -> frozenset[str]:  # type: ignore[override]
        return frozenset([params.key])

    def tick(self, ctx: SkillContext) -> Status:
        return Done("succeeded", f"read {ctx.blackboard[self.params.key]!r}")


class Sneaky(Skill):  # type: ignore[type-arg]
    """Reads a key it did not declare (a contract bug)."""

    name = "sneaky"
    outcomes = ("succeeded",)

    def tick(self, ctx: SkillContext) -> Status:
        return Done("succeeded", str(ctx.blackboard["secret"]))


class BadReturn(Skill):  # type: ignore[type-arg]
    """Returns what it must not."""

    name = "bad_return"
    outcomes = ("succeeded",)

    def tick(self, ctx: SkillContext) -> Any:
        return "done"


STUBS = [Count, Choose, Forever, Boom, Reader, Sneaky, BadReturn]


class StubBackend:
    """Backend protocol with no robot; ``fault_at_tick`` makes fault() report a fault."""

    realtime = False

    def __init__(self, fault_at_tick: int | None = None) -> None:
        self.robot = None
        self.ticks = 0
        self.safe_stops = 0
        self.closed = False
        self.fault_at_tick = fault_at_tick

    def step(self, dt_s: float) -> None:
        self.ticks += 1

    def fault(self) -> str | None:
        if self.fault_at_tick is not None and self.ticks >= self.fault_at_tick:
            return "emergency stop pressed"
        return None

    def safe_stop(self) -> None:
        self.safe_stops += 1

    def telemetry(self, tick: int) -> list[Any]:
        return []

    def static_telemetry(self) -> list[Any]:
        return []

    def summary(self) -> dict[str, Any]:
        return {"backend_ticks": self.ticks}

    def close(self) -> None:
        self.closed = True


def stub_registry() -> Registry[Any]:
    reg: Registry[Any] = Registry("chargehand.skills")
    for cls in STUBS:
        reg.add(cls.name, cls)
    return reg
