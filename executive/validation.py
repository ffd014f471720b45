"""Validate plain data against a pydantic model and report problems at file:line:col.

Data read from YAML is round-tripped through JSON so that pydantic's strict JSON rules apply:
an integer is a valid float, a list is a valid tuple, but a string is never a number and
``yes`` is never silently a number. Every pydantic error becomes a :class:`Diagnostic`
saying which field, what was expected and what was found.
"""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Iterable, Mapping
from typing import Any

from pydantic import BaseModel, ValidationError

from executive.errors import Diagnostic
from executive.mission import NAME_PATTERN
from executive.params import unit_of
from executive.yamlsrc import KeyPath, Locator


def describe_value(value: Any) -> str:
    """A short, YAML-flavoured rendering of a found value for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"'{value}'" if len(value) < 60 else f"'{value[:57]}...'"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}" if len(value) > 6 else json.dumps(list(value), default=str)
    return repr(value)


def close_matches(word: str, choices: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` when a close choice exists, else ``""``."""
    found = difflib.get_close_matches(word, list(choices), n=2, cutoff=0.6)
    return f" (did you mean {' or '.join(repr(f) for f in found)}?)" if found else ""


def _expected(err: Mapping[str, Any], unit: str) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    u = f" {unit}" if unit else ""
    bounds = {"greater_than": ("greater than", "gt"), "greater_than_equal": ("at least", "ge"),
              "less_than": ("less than", "lt"), "less_than_equal": ("at most", "le")}
    if kind in bounds:
        word, key = bounds[kind]
        bound = ctx.get(key)
        return f"a value {word} {bound:g}{u}" if isinstance(bound, (int, float)) else f"a value {word} {bound}{u}"
    simple = {
        "float_type": f"a number{' (' + unit + ')' if unit else ''}", "float_parsing": "a number",
        "int_type": "an integer", "int_from_float": "an integer", "int_parsing": "an integer",
        "bool_type": "true or false", "string_type": "a string", "list_type": "a list",
        "tuple_type": "a list", "dict_type": "a mapping", "model_type": "a mapping",
        "model_attributes_type": "a mapping", "finite_number": "a finite number",
        "none_required": "null",
    }
    if kind in simple:
        return simple[kind]
    if kind == "literal_error":
        return f"one of {ctx.get('expected')}"
    if kind == "too_short":
        return f"at least {ctx.get('min_length')} item(s)"
    if kind == "too_long":
        return f"at most {ctx.get('max_length')} item(s)"
    if kind == "string_pattern_mismatch":
        if ctx.get("pattern") == NAME_PATTERN:
            return "a lower snake case name (a-z, 0-9, _; starting with a letter)"
        return f"text matching {ctx.get('pattern')}"
    msg = str(err.get("msg", "a valid value"))
    return msg.replace("Input should be ", "").replace("Value error, ", "")


def _field_info(model: type[BaseModel], loc: tuple[Any, ...]) -> Any:
    """The FieldInfo of ``loc`` inside ``model`` when it can be followed, else None."""
    current: Any = model
    info = None
    for part in loc:
        fields = getattr(current, "model_fields", None)
        if not isinstance(part, str) or fields is None or part not in fields:
            return info if isinstance(part, int) else None
        info = fields[part]
        current = info.annotation
    return info


def _dotted(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return value
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


def parse(model: type[BaseModel], data: Any, context: dict[str, Any] | None = None) -> BaseModel:
    """``data`` as an instance of ``model`` under the mission rules (strict JSON semantics).
    Raises pydantic's ValidationError."""
    return model.model_validate_json(json.dumps(_jsonable(data), allow_nan=True), context=context)


def validate_model(model: type[BaseModel], data: Any, locator: Locator, path: KeyPath,
                   what: str = "", prefix: str = "", noun: str = "key",
                   context: dict[str, Any] | None = None) -> tuple[BaseModel | None, list[Diagnostic]]:
    """Validate ``data`` (found at ``path`` in the file) against ``model``.

    Messages read ``<what>: <prefix><field>: expected ..., found ...``; ``what`` names the
    owner (``"state 'touch' (skill 'touch_cover')"``, or ``""`` at the top level), ``prefix``
    the section (``"params."``, ``"limits."``), ``noun`` what an unknown key is called.
    ``context`` reaches pydantic validators (``mission_dir`` for :data:`MissionFile`).
    Returns the model instance and no diagnostics, or None and the diagnostics.
    """
    try:
        text = json.dumps(_jsonable(data), allow_nan=True)
        return model.model_validate_json(text, context=context), []
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
    diags = []
    allowed = list(model.model_fields)
    lead = f"{what}: " if what else ""
    for err in errors:
        loc = tuple(err["loc"])
        kind = err["type"]
        where = path + loc
        if kind == "extra_forbidden":
            key = str(loc[-1])
            parent = _field_info(model, loc[:-1])
            keys = allowed if parent is None else list(getattr(parent.annotation, "model_fields", allowed))
            inside = _dotted(loc[:-1])
            section = f" in {prefix}{inside}" if inside else (f" in {prefix.rstrip('.')}" if prefix else "")
            msg = (f"{lead}unknown {noun} '{key}'{section}{close_matches(key, keys)}; "
                   f"allowed: {', '.join(keys)}")
            diags.append(locator.diag(where, msg, key=True))
        elif kind == "missing":
            section = f" in {prefix.rstrip('.')}" if prefix else ""
            diags.append(locator.diag(where[:-1] if where else where,
                                      f"{lead}missing required {noun} '{_dotted(loc)}'{section}"))
        elif kind == "value_error":
            text = str(err.get("msg", "")).removeprefix("Value error, ")
            field = f"{prefix}{_dotted(loc)}: " if loc else (f"{prefix.rstrip('.')}: " if prefix else "")
            diags.append(locator.diag(where, f"{lead}{field}{text}"))
        else:
            info = _field_info(model, loc)
            unit = unit_of(info) if info is not None else ""
            field = f"{prefix}{_dotted(loc)}: " if loc else ""
            found = describe_value(err.get("input"))
            diags.append(locator.diag(where, f"{lead}{field}expected {_expected(err, unit)}, found {found}"))
    return None, diags
