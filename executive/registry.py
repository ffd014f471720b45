"""Find skills, backends and CLI commands through entry points.

Built-in ones register exactly like third-party plugins, in ``pyproject.toml``::

    [project.entry-points."chargehand.skills"]
    my_skill = "my_package.skills:MySkill"

Groups: ``chargehand.skills`` (Skill classes), ``chargehand.backends`` (backend factories,
see :mod:`executive.backend`), ``chargehand.commands`` (CLI subcommands, see
:mod:`executive.cli.main`). An entry that fails to import is kept with its error, so
``chargehand skills`` can say why instead of skipping it silently.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any, Generic, TypeVar

from executive.errors import RegistryError
from executive.validation import close_matches

SKILLS_GROUP = "chargehand.skills"
BACKENDS_GROUP = "chargehand.backends"
COMMANDS_GROUP = "chargehand.commands"

T = TypeVar("T")


@dataclass
class Registry(Generic[T]):
    """Loaded entries of one group, and the ones that failed (name -> reason)."""

    group: str
    entries: dict[str, T] = field(default_factory=dict)
    broken: dict[str, str] = field(default_factory=dict)
    origins: dict[str, str] = field(default_factory=dict)

    def get(self, name: str) -> T:
        """The entry called ``name``. Raises RegistryError naming close installed ones."""
        if name in self.entries:
            return self.entries[name]
        if name in self.broken:
            raise RegistryError(f"{self.group} entry '{name}' is installed but failed to load: "
                                f"{self.broken[name]}")
        installed = ", ".join(sorted(self.entries)) or "none"
        raise RegistryError(f"unknown {self.kind} '{name}'{close_matches(name, self.entries)}; "
                            f"installed: {installed}")

    @property
    def kind(self) -> str:
        return self.group.rsplit(".", 1)[-1].rstrip("s")

    def add(self, name: str, obj: T, origin: str = "code") -> None:
        """Register ``obj`` under ``name`` directly (tests, embedding)."""
        self.entries[name] = obj
        self.origins[name] = origin


def _reason(exc: BaseException) -> str:
    last = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    where = f" ({last.filename}:{last.lineno})" if last else ""
    return f"{type(exc).__name__}: {exc}{where}"


def load_group(group: str, check: Any = None) -> Registry[Any]:
    """Load every entry point of ``group``. ``check(name, obj)`` may raise to reject one."""
    reg: Registry[Any] = Registry(group)
    for ep in sorted(entry_points(group=group), key=lambda e: e.name):
        try:
            obj = ep.load()
            if check is not None:
                check(ep.name, obj)
        except Exception as exc:  # a broken plugin must not break the others
            reg.broken[ep.name] = _reason(exc)
            continue
        reg.entries[ep.name] = obj
        reg.origins[ep.name] = f"{ep.value} ({ep.dist.name if ep.dist else '?'})"
    return reg


def _check_skill(name: str, obj: Any) -> None:
    from executive.skill import Skill

    if not (isinstance(obj, type) and issubclass(obj, Skill)):
        raise RegistryError(f"expected a subclass of executive.skill.Skill, found {obj!r}")
    if obj.name != name:
        raise RegistryError(f"entry point name '{name}' differs from the class's name '{obj.name}'")


def load_skills() -> Registry[Any]:
    """Every installed skill class, by name."""
    return load_group(SKILLS_GROUP, _check_skill)


def load_backends() -> Registry[Any]:
    """Every installed backend factory, by name."""
    return load_group(BACKENDS_GROUP)


def load_commands() -> Registry[Any]:
    """Every installed CLI subcommand class, by name."""
    return load_group(COMMANDS_GROUP)
