"""Helpers to declare skill parameters with units, and to describe them.

Declare a parameter with :func:`param` inside a :class:`executive.skill.SkillParams` model::

    class Params(SkillParams):
        speed_mps: float = param(0.05, unit="m/s", gt=0, le=0.25, doc="approach speed")
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, Field, ValidationInfo
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

_MISSING: Any = PydanticUndefined


def param(default: Any = _MISSING, *, unit: str = "", doc: str = "", **constraints: Any) -> Any:
    """A pydantic ``Field`` carrying a unit (``"N"``, ``"m/s"``, ``"s"``; ``""`` when unitless)
    and a description. ``constraints`` are pydantic's (``gt``, ``ge``, ``lt``, ``le``,
    ``min_length``, ...). Omit ``default`` for a required parameter."""
    extra = {"unit": unit} if unit else None
    return Field(default, description=doc or None, json_schema_extra=extra, **constraints)


def _existing_file(value: str, info: ValidationInfo) -> str:
    base = (info.context or {}).get("mission_dir")
    try:
        path = Path(value).expanduser()
    except RuntimeError as exc:  # '~nosuchuser/...'
        raise ValueError(f"expected an existing file, found '{value}' ({exc})") from None
    if not path.is_absolute() and base is not None:
        path = Path(base) / path
    if not path.is_file():
        raise ValueError(f"expected an existing file, found '{value}' (no file at {path})")
    return str(path)


MissionFile = Annotated[str, AfterValidator(_existing_file)]
"""A parameter naming a file: relative paths are taken from the mission file's folder; the file
must exist when the mission is checked (before anything moves). The validated value is the
resolved path."""


@dataclass(frozen=True)
class ParamInfo:
    """A parameter as shown to users (``chargehand skills``)."""

    name: str
    type: str
    unit: str
    default: str
    required: bool
    constraints: str
    doc: str


def _type_name(annotation: Any) -> str:
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "")


def _constraints(info: FieldInfo) -> str:
    parts = []
    symbols = {"gt": ">", "ge": ">=", "lt": "<", "le": "<=", "min_length": "len >=", "max_length": "len <="}
    for meta in info.metadata:
        for attr, sym in symbols.items():
            value = getattr(meta, attr, None)
            if value is not None:
                parts.append(f"{sym} {value}")
    return ", ".join(parts)


def unit_of(info: FieldInfo) -> str:
    """The unit recorded by :func:`param`, or ``""``."""
    extra = info.json_schema_extra
    return str(extra.get("unit", "")) if isinstance(extra, dict) else ""


def describe_params(model: type[BaseModel]) -> list[ParamInfo]:
    """One :class:`ParamInfo` per field of ``model``, in declaration order."""
    out = []
    for name, info in model.model_fields.items():
        required = info.is_required()
        default = "" if required else repr(info.get_default(call_default_factory=True))
        out.append(ParamInfo(name, _type_name(info.annotation), unit_of(info), default,
                             required, _constraints(info), info.description or ""))
    return out
