"""Helpers to declare skill parameters with units, and to describe them.

Quantities that reach the robot have one type each, with one range and one unit, shared by
every skill (the mission's ``limits`` then narrow them at load time)::

    class Params(SkillParams):
        speed_mps: SpeedMps = param(0.05, doc="approach speed")
        force_threshold_n: ForceN = param(5.0, doc="contact when |F| passes this")
        offset_m: Vec3M = param((0.0, 0.0, 0.01), doc="offset in the tool frame")

Other parameters use :func:`param` with their own unit and bounds::

    settle_ticks: int = param(3, ge=0, le=100, doc="ticks to wait after each step")

A skill that needs a tighter range than the shared one narrows it with ``Annotated``:
``Annotated[SpeedMps, Field(le=0.05)]`` (a ``param(le=...)`` on a shared type would be
overridden by the type's own bound).
"""

from __future__ import annotations

import enum
import math
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationInfo
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

_MISSING: Any = PydanticUndefined

STRICT_CONFIG = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)
"""The one validation policy of mission data: unknown keys refused, no silent type coercion
(validated from JSON, so an integer is a valid float but a string is never a number), no NaN or
infinity, values frozen."""


class StrictModel(BaseModel):
    """Base of every model that validates mission data (sections, skill params, backend
    settings): see :data:`STRICT_CONFIG`."""

    model_config = STRICT_CONFIG


def param(default: Any = _MISSING, *, unit: str = "", doc: str = "", **constraints: Any) -> Any:
    """A pydantic ``Field`` carrying a unit (``"N"``, ``"m/s"``, ``"s"``; ``""`` when unitless)
    and a description. ``constraints`` are pydantic's (``gt``, ``ge``, ``lt``, ``le``,
    ``min_length``, ...). Omit ``default`` for a required parameter. With a shared type
    (:data:`SpeedMps`, ...) leave ``unit`` and the bounds out: the type carries them."""
    if unit:
        constraints["json_schema_extra"] = {"unit": unit}
    return Field(default, description=doc or None, **constraints)


def _unit(unit: str, *, gt: float | None = None, ge: float | None = None, le: float | None = None) -> Any:
    return Field(json_schema_extra={"unit": unit}, gt=gt, ge=ge, le=le)


SpeedMps = Annotated[float, _unit("m/s", gt=0, le=1.0)]
"""A commanded TCP speed, m/s, in (0, 1]; at load also at most ``limits.max_tcp_speed_mps``."""
AccelMps2 = Annotated[float, _unit("m/s^2", gt=0, le=10.0)]
"""A commanded TCP acceleration, m/s^2, in (0, 10]; at load at most ``limits.max_tcp_accel_mps2``."""
AngularSpeedRadps = Annotated[float, _unit("rad/s", gt=0, le=3.2)]
"""A commanded TCP angular speed, rad/s, in (0, 3.2]."""
JointSpeedRadps = Annotated[float, _unit("rad/s", gt=0, le=3.2)]
"""A commanded joint speed, rad/s, in (0, 3.2]; at load at most ``limits.max_joint_speed_radps``."""
JointAccelRadps2 = Annotated[float, _unit("rad/s^2", gt=0, le=40.0)]
"""A commanded joint acceleration, rad/s^2, in (0, 40]."""
ForceN = Annotated[float, _unit("N", gt=0, le=1000.0)]
"""A force threshold or limit, N, in (0, 1000]; at load below ``limits.max_force_n``."""
TorqueNm = Annotated[float, _unit("N m", gt=0, le=100.0)]
"""A torque threshold or limit, N m, in (0, 100]; at load below ``limits.max_torque_nm``."""
DistanceM = Annotated[float, _unit("m", ge=0, le=2.0)]
"""A distance or length, m, in [0, 2]."""
OffsetM = Annotated[float, _unit("m", ge=-2.0, le=2.0)]
"""A signed coordinate or offset, m, in [-2, 2]."""
DurationS = Annotated[float, _unit("s", ge=0, le=86400.0)]
"""A duration, s, in [0, 86400]."""
AngleRad = Annotated[float, _unit("rad", ge=-2 * math.pi, le=2 * math.pi)]
"""An angle, rad, in [-2 pi, 2 pi]."""
AngleDeg = Annotated[float, _unit("deg", ge=-360.0, le=360.0)]
"""An angle, degrees, in [-360, 360]."""
Vec3M = tuple[OffsetM, OffsetM, OffsetM]
"""A 3-vector of offsets or a position, m."""
JointsRad = tuple[AngleRad, AngleRad, AngleRad, AngleRad, AngleRad, AngleRad]
"""Six joint angles (shoulder pan ... wrist 3), rad."""


def _unit_vector(value: tuple[float, float, float]) -> tuple[float, float, float]:
    norm = math.sqrt(sum(v * v for v in value))
    if abs(norm - 1.0) > 1e-3:
        raise ValueError(f"expected a unit vector (length 1), found length {norm:.4g}")
    return value


UnitVec3 = Annotated[tuple[float, float, float], AfterValidator(_unit_vector)]
"""A direction: three numbers of length 1 (within 1e-3)."""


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


def type_name(annotation: Any) -> str:
    """A parameter type as a mission author reads it: ``float``, ``float | null``,
    ``tuple[float, float, float]``, ``one of 'tcp', 'base'``, a model's class name; the
    metadata of ``Annotated`` (units, bounds, validators) left out (shown separately)."""
    origin, args = get_origin(annotation), get_args(annotation)
    if annotation is type(None) or annotation is None:
        return "null"
    if origin is Annotated:
        return type_name(args[0])
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin is Union or isinstance(annotation, types.UnionType):
        return " | ".join(type_name(a) for a in args)
    if origin is not None:
        name = getattr(origin, "__name__", "") or str(origin).replace("typing.", "")
        inner = ", ".join("..." if a is Ellipsis else type_name(a) for a in args)
        return f"{name}[{inner}]" if args else name
    if isinstance(annotation, type):
        return annotation.__name__
    return getattr(annotation, "__name__", None) or type(annotation).__name__


def _bounds(metadata: Any) -> list[str]:
    parts = []
    symbols = {"gt": ">", "ge": ">=", "lt": "<", "le": "<=", "min_length": "len >=", "max_length": "len <="}
    for meta in metadata:
        if isinstance(meta, FieldInfo):  # a shared type's Field(gt=...): its bounds are its metadata
            parts += _bounds(meta.metadata)
            continue
        for attr, sym in symbols.items():
            value = getattr(meta, attr, None)
            if value is not None:
                parts.append(f"{sym} {value}")
    return parts


def _nested_bounds(annotation: Any) -> list[str]:
    """Bounds of the one shared type inside ``annotation`` (``ForceN | None``), else none."""
    if get_origin(annotation) is Annotated:
        return _bounds(annotation.__metadata__)
    if get_origin(annotation) is Union or isinstance(annotation, types.UnionType):
        found = [b for a in get_args(annotation) if (b := _nested_bounds(a))]
        return found[0] if len(found) == 1 else []
    return []


def _constraints(info: FieldInfo) -> str:
    return ", ".join(_bounds(info.metadata) or _nested_bounds(info.annotation))


def _plain(value: Any) -> Any:
    """A default as mission YAML would write it (models and tuples as mappings and lists)."""
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value


def default_text(value: Any) -> str:
    """A parameter's default as a mission author writes it: ``0.05``, ``'tcp'``, ``null``,
    ``[0.0, 0.0, 0.01]``, ``{file: null, gain: 0.6}``; never a repr with a memory address."""
    value = _plain(value)
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(default_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {default_text(v)}" for k, v in value.items()) + "}"
    return type(value).__name__


def _unit_in(annotation: Any) -> str:
    """The unit carried by a shared type inside ``annotation`` (``ForceN | None``,
    ``tuple[OffsetM, ...]``), or ``""``."""
    for meta in getattr(annotation, "__metadata__", ()):
        extra = getattr(meta, "json_schema_extra", None)
        if isinstance(extra, dict) and "unit" in extra:
            return str(extra["unit"])
    for arg in get_args(annotation):
        unit = _unit_in(arg)
        if unit:
            return unit
    return ""


def unit_of(info: FieldInfo) -> str:
    """The unit of a field: from :func:`param` or from its shared type, else ``""``."""
    extra = info.json_schema_extra
    if isinstance(extra, dict) and "unit" in extra:
        return str(extra["unit"])
    return _unit_in(info.annotation)


def describe_params(model: type[BaseModel]) -> list[ParamInfo]:
    """One :class:`ParamInfo` per field of ``model``, in declaration order."""
    out = []
    for name, info in model.model_fields.items():
        required = info.is_required()
        default = "" if required else default_text(info.get_default(call_default_factory=True))
        out.append(ParamInfo(name, type_name(info.annotation), unit_of(info), default,
                             required, _constraints(info), info.description or ""))
    return out
