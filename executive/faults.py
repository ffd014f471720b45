"""Named, parameterized fault injections for runs, campaigns and tests.

A fault is an entry point of the group ``chargehand.faults`` (built-in ones live in
``skills.faults``; a plugin adds its own the same way). The executive never imports them: it
parses the user's text (``--faults NAME[:key=value,...],...``), looks each name up, validates its
parameters with the fault's pydantic model, and applies it to a run between the backend's start
and the runner's construction (:func:`apply_faults`), through the protocol below:

- ``Fault.overrides(params)``: ``--set``-style overrides the fault needs on the mission (e.g. a
  state timeout), checked like the file before anything runs;
- ``Fault.check(mission, params)``: why it cannot apply to the checked mission (no such state);
- ``Fault.apply(run, params)``: arms the fault on the started backend (a simulated sensor or
  mechanism failing at a given simulated time) or on the mission's tree (a skill that raises or
  hangs). It must not move the robot and must not block.

A backend that supports faults reports what happened through its summary (``faults`` key).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from pydantic import BaseModel, ValidationError

from executive.errors import ChargehandError
from executive.registry import Registry, load_group
from executive.validation import close_matches

FAULTS_GROUP = "chargehand.faults"
MAX_FAULTS = 64
"""Most faults one ``--faults`` list names."""


@dataclass(frozen=True)
class FaultSpec:
    """One fault as the user wrote it: ``name`` and raw ``params`` (parsed scalars)."""

    name: str
    params: tuple[tuple[str, Any], ...] = ()

    @property
    def label(self) -> str:
        """``name`` or ``name:k=v,k=v``: the text that selects exactly this fault."""
        if not self.params:
            return self.name
        return self.name + ":" + ",".join(f"{k}={_text(v)}" for k, v in self.params)


@dataclass
class FaultRun:
    """What a fault's ``apply`` may touch: the started backend (its own type), the backend's
    name, the checked mission (its tree's skill classes may be wrapped) and the run's seed."""

    backend: Any
    backend_name: str
    mission: Any
    seed: int


@runtime_checkable
class Fault(Protocol):
    """An entry of ``chargehand.faults``.

    Attributes:
        name: the entry point's name.
        description: what it injects, when, and what a safe ending looks like.
        backends: backends it works on (``()``: any backend, e.g. a skill fault).
        params_model: pydantic model of its parameters (unknown keys refused).
    """

    name: str
    description: str
    backends: tuple[str, ...]
    params_model: type[BaseModel]

    def overrides(self, params: Any) -> list[str]:
        """``key.path=value`` overrides the fault needs on the mission (may be empty)."""

    def check(self, mission: Any, params: Any) -> str | None:
        """Why the fault cannot apply to the checked ``mission`` (e.g. no such state), else None."""

    def apply(self, run: FaultRun, params: Any) -> None:
        """Arm the fault on ``run``. Non-blocking; never moves the robot."""


@dataclass(frozen=True)
class ResolvedFault:
    """A fault found and checked: the spec, the fault object and its validated params."""

    spec: FaultSpec
    fault: Any
    params: BaseModel

    def overrides(self) -> list[tuple[str, str]]:
        """The fault's overrides, labelled so that messages name the ``--faults`` entry."""
        return [(f"--faults {self.spec.label}", o) for o in self.fault.overrides(self.params)]


def load_faults() -> Registry[Any]:
    """Every installed fault, by name (an entry that is a class is instantiated without arguments)."""
    registry = load_group(FAULTS_GROUP)
    for name, obj in list(registry.entries.items()):
        if isinstance(obj, type):
            try:
                registry.entries[name] = obj()
            except Exception as exc:  # a broken plugin must not break the others
                del registry.entries[name]
                registry.broken[name] = f"{type(exc).__name__}: {exc}"
    return registry


def _scalar(text: str) -> Any:
    """``3`` -> 3, ``0.5`` -> 0.5, ``true`` -> True, ``a/b`` -> 'a/b'; ``x;y;z`` -> a list."""
    if ";" in text:
        return [_scalar(t) for t in text.split(";")]
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _text(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return ";".join(_text(v) for v in value)
    return str(value).lower() if isinstance(value, bool) else str(value)


def parse_faults(texts: Sequence[str], where: str = "--faults") -> list[FaultSpec]:
    """Parse ``NAME[:key=value,key=value],NAME2,...`` (repeatable); a list value is written
    ``a;b;c``. A comma-separated item with ``=`` but no ``:`` continues the previous fault's
    parameters. Raises ChargehandError naming the item."""
    out: list[tuple[str, list[tuple[str, Any]]]] = []
    for text in texts:
        for item in (t.strip() for t in text.split(",")):
            if not item:
                continue
            head, colon, rest = item.partition(":")
            if not colon and "=" in head:  # key=value continuing the previous fault
                if not out:
                    raise ChargehandError(f"{where}: expected NAME[:key=value,...], found '{item}' before any name")
                head, rest = "", item
            elif not head or "=" in head:
                raise ChargehandError(f"{where}: expected NAME[:key=value,...], found '{item}'")
            else:
                out.append((head, []))
            if rest:
                key, eq, value = rest.partition("=")
                if not eq or not key.strip() or not value.strip():
                    raise ChargehandError(f"{where} {out[-1][0]}: expected key=value, found '{rest}'")
                out[-1][1].append((key.strip(), _scalar(value.strip())))
    if len(out) > MAX_FAULTS:
        raise ChargehandError(f"{where}: expected at most {MAX_FAULTS} faults, found {len(out)}")
    return [FaultSpec(name, tuple(params)) for name, params in out]


def resolve_faults(specs: Sequence[FaultSpec], registry: Registry[Any], backend: str,
                   where: str = "--faults") -> list[ResolvedFault]:
    """Find and check every fault for ``backend``. Raises ChargehandError (exit 2) naming the
    fault and the parameter: unknown name, wrong backend, bad or unknown parameter."""
    out = []
    for spec in specs:
        if spec.name not in registry.entries:
            if spec.name in registry.broken:
                raise ChargehandError(f"{where} {spec.name}: installed but failed to load: "
                                      f"{registry.broken[spec.name]}")
            raise ChargehandError(f"{where}: unknown fault '{spec.name}'{close_matches(spec.name, registry.entries)};"
                                  f" installed: {', '.join(sorted(registry.entries)) or 'none'}")
        fault = registry.entries[spec.name]
        if fault.backends and backend not in fault.backends:
            raise ChargehandError(f"{where} {spec.name}: works on the {', '.join(fault.backends)} backend, "
                                  f"the mission runs on '{backend}'")
        try:
            params = fault.params_model.model_validate(dict(spec.params))
        except ValidationError as exc:
            problems = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'params'}: {e['msg']}" for e in exc.errors())
            allowed = ", ".join(fault.params_model.model_fields)
            raise ChargehandError(f"{where} {spec.name}: {problems} (parameters: {allowed or 'none'})") from None
        out.append(ResolvedFault(spec, fault, params))
    return out


def check_faults(faults: Sequence[ResolvedFault], mission: Any) -> None:
    """Each fault's own check against the checked ``mission``; raises ChargehandError (exit 2)."""
    for f in faults:
        problem = f.fault.check(mission, f.params)
        if problem:
            raise ChargehandError(problem if problem.startswith("--faults") else f"--faults {f.spec.name}: {problem}")


def apply_faults(faults: Sequence[ResolvedFault], run: FaultRun) -> None:
    """Arm every fault on ``run`` (after the backend started, before the runner is built)."""
    for f in faults:
        f.fault.apply(run, f.params)


def describe_faults(registry: Registry[Any]) -> list[str]:
    """One line per installed fault: name, backends, parameters with defaults, description."""
    lines = []
    for name in sorted(registry.entries):
        fault = registry.entries[name]
        params = ", ".join(f"{k}=REQUIRED" if v.is_required() else f"{k}={v.default!r}"
                           for k, v in fault.params_model.model_fields.items())
        lines.append(f"{name} [{', '.join(fault.backends) or 'any backend'}] ({params}): {fault.description}")
    return lines
