"""``--set key.path=value`` overrides, applied to the raw mission before it is checked.

A path starts either with a top-level section (``limits.max_force_n=120``,
``robot.backend=mock``, ``blackboard.standoff_m=0.25``) or with state names from the root
down, then keys inside that state (``open_cover.touch.params.force_threshold_n=8``,
``insert.timeout_s=30``). The value is read as YAML (``0.1``, ``true``, ``[0, 0, 1]``,
``text``). The override is then validated exactly like the file, and messages about it name
the ``--set`` argument instead of a line.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

from executive.errors import Diagnostic, MissionError
from executive.yaml12 import MAX_VALUE_BYTES
from executive.yamlsrc import KeyPath, Locator, parse_yaml

TOP_LEVEL = ("name", "version", "description", "robot", "limits", "blackboard", "root")


def _state_children(state: Any) -> dict[str, Any] | None:
    if not isinstance(state, dict):
        return None
    for key in ("states", "parallel"):
        if isinstance(state.get(key), dict):
            return state[key]
    return None


def resolve_path(raw: dict[str, Any], dotted: str) -> KeyPath:
    """Turn ``a.b.c`` into a key path in the raw document. Raises ValueError when a state
    name in it does not exist."""
    parts = dotted.split(".")
    if not all(parts):
        raise ValueError(f"expected a dotted key path like 'limits.max_force_n', found '{dotted}'")
    if parts[0] in TOP_LEVEL:
        return tuple(parts)
    path: KeyPath = ("root",)
    state = raw.get("root")
    i = 0
    while i < len(parts):
        children = _state_children(state)
        if children is None or parts[i] not in children or not isinstance(state, dict):
            break
        field = "states" if isinstance(state.get("states"), dict) else "parallel"
        path += (field, parts[i])
        state = children[parts[i]]
        i += 1
    if i == 0:
        names = ", ".join(sorted(_state_children(raw.get("root")) or {}))
        raise ValueError(f"'{parts[0]}' is neither a top-level section ({', '.join(TOP_LEVEL)}) "
                         f"nor a state of the root (states: {names or 'none'})")
    if i == len(parts):
        raise ValueError(f"'{dotted}' names a state; name a key inside it, e.g. "
                         f"'{dotted}.params.<name>' or '{dotted}.timeout_s'")
    return path + tuple(parts[i:])


def _set(raw: Any, path: KeyPath, value: Any) -> None:
    node = raw
    for part in path[:-1]:
        if not isinstance(node, dict):
            raise ValueError(f"cannot set '{part}': its parent is not a mapping")
        node = node.setdefault(part, {})
    if not isinstance(node, dict):
        raise ValueError(f"cannot set '{path[-1]}': its parent is not a mapping")
    node[path[-1]] = value


def apply_overrides(raw: Any, locator: Locator, overrides: Sequence[str | tuple[str, str]]) -> Any:
    """Return a copy of ``raw`` with every ``key.path=value`` applied, and update
    ``locator`` so messages about overridden values name the ``--set`` argument (an entry
    ``(label, "key.path=value")`` names ``label`` instead, e.g. ``--rate-hz 300``).

    Raises MissionError listing every malformed override.
    """
    if not overrides:
        return raw
    if not isinstance(raw, dict):
        return raw
    out = copy.deepcopy(raw)
    diags = []
    for entry in overrides:
        where, item = entry if isinstance(entry, tuple) else (f"--set {entry}", entry)
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            diags.append(Diagnostic(where, 0, 0, "expected key.path=value, found no '='"))
            continue
        if len(text.encode("utf-8", "surrogatepass")) > MAX_VALUE_BYTES:
            diags.append(Diagnostic(where, 0, 0, f"expected a value of at most {MAX_VALUE_BYTES} bytes, "
                                                 f"found {len(text)} characters"))
            continue
        try:  # the same YAML rules as the file (YAML 1.2 core schema, the same limits, no cycles)
            value = parse_yaml(text, where)[0] if text.strip() else ""
        except MissionError as exc:
            reason = "; ".join(d.message for d in exc.diagnostics)
            diags.append(Diagnostic(where, 0, 0, f"expected a YAML value after '=', found '{text}' ({reason})"))
            continue
        try:
            path = resolve_path(out, key.strip())
            _set(out, path, value)
        except ValueError as exc:
            diags.append(Diagnostic(where, 0, 0, str(exc)))
            continue
        locator.relocate(path, where)
    if diags:
        raise MissionError(diags)
    return out
