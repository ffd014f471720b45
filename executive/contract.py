"""The skill contract checks, in the spirit of scikit-learn's ``check_estimator``: one set of
checks every registered skill (built-in or plugin) must pass.

Run by ``chargehand check-skill NAME`` and by the test suite over every installed skill:

- ``declarations``: name, outcomes, failures, blackboard keys, a summary docstring;
- ``params``: the parameter model refuses unknown keys, documents every field and accepts the
  skill's :meth:`~executive.skill.Skill.contract_example`;
- ``lifecycle``: on a fresh ``mock`` robot, ``start``, ``tick`` until ``Done`` (at most
  :data:`MAX_TICKS` control periods of :data:`DT_S`), a declared outcome, a ``failed`` with a
  reason, ``stop`` twice (idempotent), the robot at rest afterwards;
- ``stop_brakes``: ``stop`` in mid-motion leaves the robot stopped instead of letting the
  motion finish (skipped when the skill does not move the robot in its first ticks).

The mock backend is found through the ``chargehand.backends`` entry points (the executive does
not import it). Every check runs in the calling thread and blocks for the simulated ticks (a
few hundred milliseconds of wall time for most skills).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from pydantic import BaseModel, ValidationError

from executive.blackboard import Blackboard
from executive.mission import LimitsSpec
from executive.registry import load_backends
from executive.skill import FAILED, RUNNING, Done, Skill, SkillContext
from executive.validation import parse

NAME = re.compile(r"^[a-z][a-z0-9_]*$")
DT_S = 0.008
"""The control period the lifecycle checks tick at, s (125 Hz, the default rate)."""
MAX_TICKS = 200
"""Ticks the lifecycle check waits for ``Done`` before stopping the skill (1.6 s)."""
_REST_TICKS = 250

CheckStatus = Literal["passed", "failed", "skipped"]


@dataclass(frozen=True)
class CheckResult:
    """One contract check of one skill.

    Attributes:
        check: ``declarations``, ``params``, ``lifecycle`` or ``stop_brakes``.
        status: ``passed``, ``failed`` or ``skipped``.
        problems: what failed (or why it was skipped), one sentence each.
    """

    check: str
    status: CheckStatus
    problems: tuple[str, ...] = field(default_factory=tuple)


class _ContractFailure(Exception):
    """A check cannot go on (the example does not validate, a hook raised)."""


def check_declarations(cls: type[Skill[Any]]) -> list[str]:
    """Problems with the class attributes of ``cls`` (empty when sound)."""
    out = []
    if not NAME.match(cls.name):
        out.append(f"name: expected lower_case_with_underscores, found '{cls.name}'")
    if not cls.outcomes:
        out.append("outcomes: expected at least one outcome, found none")
    if len(set(cls.outcomes)) != len(cls.outcomes):
        out.append(f"outcomes: expected distinct names, found {list(cls.outcomes)}")
    bad = [o for o in cls.all_outcomes() if not NAME.match(o)]
    if bad:
        out.append(f"outcomes: expected lower_case_with_underscores, found {bad}")
    extra = sorted(set(cls.failures) - set(cls.outcomes))
    if extra:
        out.append(f"failures: {extra} are not in outcomes {list(cls.outcomes)}")
    if not cls.summary():
        out.append("the class has no docstring: its first paragraph is the skill's description")
    bad = [k for k in cls.reads + cls.writes if not NAME.match(k)]
    if bad:
        out.append(f"reads/writes: expected lower_case_with_underscores keys, found {bad}")
    return out


def _required(model: type[BaseModel]) -> list[str]:
    return [name for name, info in model.model_fields.items() if info.is_required()]


def _missing_example(cls: type[Skill[Any]], exc: ValidationError) -> str:
    """The message for an example that does not validate, saying what to add."""
    problems = "; ".join(f"params.{'.'.join(str(p) for p in e['loc']) or '(root)'}: {e['msg']}"
                         for e in exc.errors())
    if getattr(cls.contract_example, "__func__", None) is getattr(Skill.contract_example, "__func__", None):
        required = ", ".join(_required(cls.Params)) or "none"
        return (f"skill '{cls.name}' has required params ({required}) but no contract_example(): add "
                "a classmethod contract_example(cls) -> tuple[dict, dict] returning example params "
                f"and the initial blackboard values it reads ({problems})")
    return f"contract_example() params do not validate: {problems}"


def example_params(cls: type[Skill[Any]]) -> tuple[BaseModel, dict[str, Any]]:
    """The validated params and the blackboard of ``cls.contract_example()``. Raises
    :class:`_ContractFailure` with what to fix."""
    try:
        raw, blackboard = cls.contract_example()
    except Exception as exc:
        raise _ContractFailure(f"contract_example() raised {type(exc).__name__}: {exc}") from None
    try:
        return parse(cls.Params, raw), dict(blackboard)
    except ValidationError as exc:
        raise _ContractFailure(_missing_example(cls, exc)) from None


def check_params_schema(cls: type[Skill[Any]]) -> list[str]:
    """Problems with the parameter model of ``cls`` and its contract example."""
    if not (isinstance(cls.Params, type) and issubclass(cls.Params, BaseModel)):
        return [f"Params: expected a pydantic model (a SkillParams subclass), found {cls.Params!r}"]
    out = []
    if cls.Params.model_config.get("extra") != "forbid":
        out.append("Params: unknown params must be refused: derive it from executive.skill.SkillParams")
    try:
        schema = cls.Params.model_json_schema()
        if schema.get("type") != "object":
            out.append(f"Params: expected a JSON Schema object, found type {schema.get('type')!r}")
    except Exception as exc:
        out.append(f"Params: no JSON Schema ({type(exc).__name__}: {exc})")
    undocumented = [n for n, info in cls.Params.model_fields.items() if not info.description]
    if undocumented:
        out.append(f"params {undocumented} have no doc: declare them with param(..., doc='...')")
    try:
        example_params(cls)
    except _ContractFailure as exc:
        out.append(str(exc))
    return out


class _Bench:
    """One skill built from its contract example, started on a fresh mock robot."""

    def __init__(self, cls: type[Skill[Any]], make_backend: Callable[[], Any]) -> None:
        params, blackboard = example_params(cls)
        self.backend = make_backend()
        self.clock_s = 0.0
        view = Blackboard(blackboard).view(cls.name, cls.blackboard_reads(params), cls.blackboard_writes(params))
        self.ctx = SkillContext(robot=self.backend.robot, blackboard=view, limits=LimitsSpec(),
                                state_path=cls.name, now_s=lambda: self.clock_s,
                                log=lambda level, text: None, publish=lambda record: None)
        self.skill = cls(params)
        self.call("start")

    def call(self, hook: str) -> Any:
        try:
            return getattr(self.skill, hook)(self.ctx)
        except Exception as exc:
            raise _ContractFailure(f"{hook}() raised {type(exc).__name__}: {exc}") from None

    def step(self) -> None:
        self.backend.step(DT_S)
        self.clock_s += DT_S

    def moving(self) -> bool:
        return str(self.backend.robot.state().motion.value) == "moving"

    def settle(self) -> None:
        for _ in range(_REST_TICKS):
            if not self.moving():
                return
            self.step()


def _check_status(cls: type[Skill[Any]], status: Any) -> str | None:
    if status is RUNNING:
        return None
    if not isinstance(status, Done):
        return f"tick() returned {status!r}; expected RUNNING or Done(outcome, reason)"
    if status.outcome not in cls.all_outcomes():
        return f"tick() returned undeclared outcome '{status.outcome}'; declared: {list(cls.all_outcomes())}"
    if not isinstance(status.reason, str):
        return f"Done.reason: expected a string, found {status.reason!r}"
    if status.outcome == FAILED and not status.reason:
        return "tick() returned Done('failed') without a reason: a failure says why"
    return None


def check_lifecycle(cls: type[Skill[Any]], make_backend: Callable[[], Any]) -> list[str]:
    """Problems running ``cls`` through start, ticks and stop on a fresh mock robot."""
    bench = _Bench(cls, make_backend)
    for _ in range(MAX_TICKS):
        status = bench.call("tick")
        problem = _check_status(cls, status)
        if problem is not None:
            bench.call("stop")
            return [problem]
        if isinstance(status, Done):
            break
        bench.step()
    bench.call("stop")
    bench.call("stop")  # idempotent
    bench.step()
    bench.settle()
    if bench.moving():
        return [f"the robot still moves {_REST_TICKS} ticks after stop(): stop must leave the robot safe"]
    return []


def check_stop_brakes(cls: type[Skill[Any]], make_backend: Callable[[], Any]) -> tuple[list[str], str]:
    """``(problems, skip reason)``: ``stop`` mid-motion must brake, not let the motion finish.
    The skip reason is ``""`` unless the skill does not move in its first ticks."""
    bench = _Bench(cls, make_backend)
    for _ in range(6):
        if isinstance(bench.call("tick"), Done):
            break
        bench.step()
        if bench.moving():
            bench.call("stop")
            bench.settle()
            motion = str(bench.backend.robot.state().motion.value)
            if motion not in ("stopped", "protective_stop"):
                return [f"stop() in mid-motion let the motion finish (the robot is '{motion}', "
                        "expected 'stopped'): call ctx.robot.stop() in stop()"], ""
            return [], ""
    bench.call("stop")
    return [], f"{cls.name} does not move the robot in its first ticks"


def mock_backend_maker() -> Callable[[], Any]:
    """A function building a fresh ``mock`` backend (default settings, the default limits,
    seed 0), found through the entry points. Raises RegistryError when none is installed."""
    factory = load_backends().get("mock")()

    def make() -> Any:
        return factory.create(factory.settings_model(), LimitsSpec(), seed=0)

    return make


def check_skill(cls: type[Skill[Any]], make_backend: Callable[[], Any] | None = None) -> list[CheckResult]:
    """Every contract check of ``cls``, in order; the robot checks are skipped when the
    declarations or params fail. ``make_backend`` defaults to :func:`mock_backend_maker`."""
    results = []
    for check, fn in (("declarations", check_declarations), ("params", check_params_schema)):
        problems = fn(cls)
        results.append(CheckResult(check, "failed" if problems else "passed", tuple(problems)))
    if any(r.status == "failed" for r in results):
        reason = ("not run: the declarations or params failed",)
        return results + [CheckResult("lifecycle", "skipped", reason), CheckResult("stop_brakes", "skipped", reason)]
    make = make_backend or mock_backend_maker()
    try:
        problems = check_lifecycle(cls, make)
    except _ContractFailure as exc:
        problems = [str(exc)]
    results.append(CheckResult("lifecycle", "failed" if problems else "passed", tuple(problems)))
    try:
        problems, skipped = check_stop_brakes(cls, make)
    except _ContractFailure as exc:
        problems, skipped = [str(exc)], ""
    status: CheckStatus = "failed" if problems else ("skipped" if skipped else "passed")
    results.append(CheckResult("stop_brakes", status, tuple(problems) or ((skipped,) if skipped else ())))
    return results
