"""Load a mission file into a checked state tree, reporting every problem at file:line:col.

Everything is validated here, before any backend exists and long before the first motion:
YAML syntax, keys, types and ranges of every section, skill names and their parameters,
backend settings, outcome wiring, reachability and blackboard data flow
(:mod:`executive.checks`). All problems found are reported together in one MissionError.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from executive.backend import ContactModel
from executive.errors import Diagnostic, MissionError
from executive.mission import (
    KIND_KEYS,
    NAME_PATTERN,
    STATE_KINDS,
    MissionSpec,
    ParallelSpec,
    SequenceSpec,
    SkillStateSpec,
)
from executive.overrides import apply_overrides
from executive.registry import Registry
from executive.tree import CompositeNode, ParallelNode, Routes, SequenceNode, SkillNode, StateNode
from executive.validation import close_matches, describe_value, validate_model
from executive.yamlsrc import KeyPath, Locator, load_yaml, parse_yaml

_NAME_RE = re.compile(NAME_PATTERN)


@dataclass
class CheckedMission:
    """A mission that passed every check.

    Attributes:
        spec: the validated top-level sections.
        root: the state tree (skill classes and params resolved).
        routes: where every outcome of every state below the root leads.
        file: where it was read from.
        backend_settings: the selected backend's validated settings model.
        locator: positions in the file (for messages at run time).
        text_sha256: SHA-256 of the mission file's text ("" for text given directly).
        overrides: the ``--set`` style overrides applied, as given.
    """

    spec: MissionSpec
    root: SequenceNode
    routes: Routes
    file: str
    backend_settings: BaseModel | None
    locator: Locator
    text_sha256: str = ""
    overrides: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.spec.name


class _Loader:
    def __init__(self, locator: Locator, skills: Registry[Any]) -> None:
        self.loc = locator
        self.skills = skills
        self.diags: list[Diagnostic] = []
        self.context = {"mission_dir": Path(locator.file).resolve().parent}

    def error(self, path: KeyPath, message: str, *, key: bool = False) -> None:
        self.diags.append(self.loc.diag(path, message, key=key))

    def check_name(self, name: Any, key_path: KeyPath, what: str) -> bool:
        if not isinstance(name, str) or not _NAME_RE.match(name):
            self.error(key_path, f"{what} name: expected lower snake case (a-z, 0-9, _; "
                                 f"starting with a letter), found {describe_value(name)}", key=True)
            return False
        return True

    def state(self, raw: Any, name: str, path: tuple[str, ...], key_path: KeyPath,
              parent: CompositeNode | None) -> StateNode | None:
        label = f"'{'/'.join(path)}'" if path else "the root state"
        if not isinstance(raw, dict):
            self.error(key_path, f"state {label}: expected a mapping with 'skill', 'states' or "
                                 f"'parallel', found {describe_value(raw)}")
            return None
        kinds = [KIND_KEYS[k] for k in raw if k in KIND_KEYS]
        if not kinds:
            found = ", ".join(map(str, raw)) or "no keys"
            self.error(key_path, f"state {label}: expected one of the keys 'skill' (a skill state), "
                                 f"'states' (a sequence) or 'parallel' (a parallel state), found {found}")
            return None
        if len(kinds) > 1:
            keys = [k for k in raw if k in KIND_KEYS]
            self.error(key_path + (keys[1],), f"state {label}: '{keys[0]}' and '{keys[1]}' cannot be "
                                              "combined; a state is one kind", key=True)
            return None
        kind = kinds[0]
        spec, diags = validate_model(STATE_KINDS[kind], raw, self.loc, key_path, f"{kind} state {label}")
        self.diags += diags
        if spec is None:
            if kind == "skill" and isinstance(raw.get("skill"), str):
                # Check the parameters too, so one run reports as much as possible.
                self.skill(SkillNode(name, path, SkillStateSpec.model_construct(
                    skill=raw["skill"], params=raw.get("params") or {}), key_path, parent))
            return None
        if isinstance(spec, SkillStateSpec):
            leaf = SkillNode(name, path, spec, key_path, parent)
            self.skill(leaf)
            return leaf
        if isinstance(spec, SequenceSpec):
            composite: CompositeNode = SequenceNode(name, path, spec, key_path, parent)
            field, children = "states", spec.states
        else:
            assert isinstance(spec, ParallelSpec)
            composite = ParallelNode(name, path, spec, key_path, parent)
            field, children = "parallel", spec.parallel
        for child_name, child_raw in children.items():
            child_key = key_path + (field, child_name)
            if not self.check_name(child_name, child_key, "state"):
                continue
            child = self.state(child_raw, child_name, path + (child_name,), child_key, composite)
            if child is not None:
                composite.children[child_name] = child
        for outcome in composite.spec.outcomes:
            self.check_name(outcome, key_path + ("outcomes",), "outcome")
        return composite

    def skill(self, node: SkillNode) -> None:
        name = node.spec.skill
        if name not in self.skills.entries:
            if name in self.skills.broken:
                msg = f"skill '{name}' is installed but failed to load: {self.skills.broken[name]}"
            else:
                installed = ", ".join(sorted(self.skills.entries)) or "none"
                msg = (f"unknown skill '{name}'{close_matches(name, self.skills.entries)}; "
                       f"installed skills: {installed}")
            self.error(node.key_path + ("skill",), f"state {node.label}: {msg}")
            return
        cls = self.skills.entries[name]
        node.skill_cls = cls
        params, diags = validate_model(cls.Params, node.spec.params, self.loc,
                                       node.key_path + ("params",), f"state {node.label} (skill '{name}')",
                                       prefix="params.", noun="parameter", context=self.context)
        self.diags += diags
        node.params = params


def _settings(spec: MissionSpec, loader: _Loader, backends: Registry[Any] | None
              ) -> tuple[BaseModel | None, ContactModel | None]:
    """Validate ``robot.settings``: one section per backend name; the selected one must exist.
    Returns the selected backend's settings and its contact model (for the guard checks)."""
    if backends is None:
        return None, None
    base = ("robot", "settings")
    for name, section in spec.robot.settings.items():
        if name not in backends.entries:
            if name not in backends.broken:
                loader.error(base + (name,), f"robot.settings: unknown backend '{name}'"
                             f"{close_matches(name, backends.entries)}; installed backends: "
                             f"{', '.join(sorted(backends.entries)) or 'none'}", key=True)
            continue
        model = backends.entries[name].settings_model
        _, diags = validate_model(model, section, loader.loc, base + (name,), prefix=f"robot.settings.{name}.",
                                  noun="setting", context=loader.context)
        loader.diags += diags
    selected = spec.robot.backend
    if selected not in backends.entries:
        why = (f"installed but failed to load: {backends.broken[selected]}" if selected in backends.broken
               else f"not installed{close_matches(selected, backends.entries)}; installed backends: "
                    f"{', '.join(sorted(backends.entries)) or 'none'}")
        loader.error(("robot", "backend"), f"robot.backend: backend '{selected}' is {why}")
        return None, None
    factory = backends.entries[selected]
    settings, _ = validate_model(factory.settings_model, spec.robot.settings.get(selected, {}), loader.loc,
                                 base + (selected,), prefix=f"robot.settings.{selected}.", context=loader.context)
    check = getattr(factory, "check_rate", None)  # optional: can this backend run at this rate?
    if settings is not None and check is not None:
        problem = check(settings, spec.robot.rate_hz)
        if problem:
            loader.error(("robot", "rate_hz"), f"robot.rate_hz: {problem}")
    contact_model = getattr(factory, "contact_model", None)
    contact = contact_model(settings) if settings is not None and contact_model is not None else None
    return settings, contact


def _override_text(entry: str | tuple[str, str]) -> str:
    return entry if isinstance(entry, str) else entry[0]


def check_mission(raw: Any, locator: Locator, skills: Registry[Any],
                  backends: Registry[Any] | None = None,
                  overrides: Sequence[str | tuple[str, str]] = ()) -> CheckedMission:
    """Validate parsed mission data. Raises MissionError with every problem found."""
    from executive.checks import check_tree
    from executive.guards import check_guards

    loader = _Loader(locator, skills)
    if not isinstance(raw, dict):
        found = "an empty document" if raw is None else describe_value(raw)
        raise MissionError([locator.diag((), f"expected a mission (a mapping with name, version, "
                                             f"root, ...), found {found}")])
    # Top-level keys starting with "x-" are extension fields (e.g. YAML anchors shared by states).
    raw = {k: v for k, v in raw.items() if not (isinstance(k, str) and k.startswith("x-"))}
    spec, diags = validate_model(MissionSpec, raw, locator, ())
    loader.diags += diags
    if spec is None:
        # Still look inside the root state so one run reports as much as possible.
        if isinstance(raw.get("root"), dict):
            loader.state(raw["root"], str(raw.get("name", "mission")), (), ("root",), None)
        raise MissionError(loader.diags)
    assert isinstance(spec, MissionSpec)
    settings, contact = _settings(spec, loader, backends)
    for key in spec.blackboard:
        loader.check_name(key, ("blackboard", key), "blackboard key")
    root = loader.state(spec.root, spec.name, (), ("root",), None)
    routes: Routes = {}
    if root is not None:
        if not isinstance(root, SequenceNode):
            loader.error(("root",), f"root: expected a sequence state (with 'states' and "
                                    f"'outcomes'), found a {root.KIND} state")
        for key in ("on", "retry"):
            if key in spec.root:
                loader.error(("root", key), f"root: the root state takes no '{key}' (it has no "
                                            "siblings to go to); put it on a child state", key=True)
        if not loader.diags and isinstance(root, SequenceNode):
            routes, diags = check_tree(root, spec, locator)
            loader.diags += diags or check_guards(root, spec, locator, contact, spec.robot.rate_hz)
    if loader.diags or not isinstance(root, SequenceNode):
        raise MissionError(loader.diags)
    return CheckedMission(spec, root, routes, locator.file, settings, locator,
                          text_sha256=locator.sha256, overrides=tuple(_override_text(o) for o in overrides))


def load_mission(path: str | Path, skills: Registry[Any], backends: Registry[Any] | None = None,
                 overrides: Sequence[str | tuple[str, str]] = ()) -> CheckedMission:
    """Read, override (``key.path=value`` strings) and check a mission file.

    Blocks on file I/O only. Raises MissionError with every problem found.
    """
    raw, locator = load_yaml(path)
    raw = apply_overrides(raw, locator, overrides)
    return check_mission(raw, locator, skills, backends, overrides)


def load_mission_text(text: str, file: str, skills: Registry[Any],
                      backends: Registry[Any] | None = None,
                      overrides: Sequence[str | tuple[str, str]] = ()) -> CheckedMission:
    """Same as :func:`load_mission` for YAML text; ``file`` names it in messages."""
    raw, locator = parse_yaml(text, file)
    raw = apply_overrides(raw, locator, overrides)
    return check_mission(raw, locator, skills, backends, overrides)
