"""``chargehand skills`` shows parameter types and defaults as a mission author writes them:
no ``Annotated[...]``, no ``<class ...>``, no memory addresses, no pydantic internals."""

from __future__ import annotations

import re
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel

from executive.params import ForceN, JointsRad, MissionFile, SpeedMps, UnitVec3, Vec3M, default_text, type_name
from tests.executive.helpers import chargehand

UNREADABLE = re.compile(r"Annotated\[|<class|<function|\bat 0x[0-9a-f]+|0x[0-9a-f]{6,}|FieldInfo|typing\.|NoneType"
                        r"|Optional\[|Union\[|AfterValidator")


def test_the_listing_has_only_readable_types():
    proc = chargehand("skills")
    assert proc.returncode == 0
    assert UNREADABLE.search(proc.stdout) is None, UNREADABLE.search(proc.stdout)
    assert "  - stop_on_force_n (float | null [N], default null, > 0, <= 1000.0): " in proc.stdout
    assert "  - frame (one of 'tcp', 'base', default 'tcp'): " in proc.stdout
    assert "  - offset_m (tuple[float, float, float] [m], required): " in proc.stdout
    assert "  - q_rad (tuple[float, float, float, float, float, float] [rad], required): " in proc.stdout
    assert "  - learning (LearningParams, default {file: null, update: true, gain: 0.6, task: null}): " in proc.stdout
    assert "  - zero_ft (bool, default true): " in proc.stdout


def test_the_json_listing_too():
    proc = chargehand("skills", "--json")
    assert proc.returncode == 0 and UNREADABLE.search(proc.stdout) is None


class _Inner(BaseModel):
    gain: float = 0.5
    file: str | None = None


def test_type_names():
    assert type_name(float) == "float"
    assert type_name(SpeedMps) == "float"
    assert type_name(ForceN | None) == "float | null"
    assert type_name(Vec3M) == "tuple[float, float, float]"
    assert type_name(JointsRad) == "tuple[float, float, float, float, float, float]"
    assert type_name(UnitVec3) == "tuple[float, float, float]"
    assert type_name(MissionFile | None) == "str | null"
    assert type_name(Literal["tcp", "base"]) == "one of 'tcp', 'base'"
    assert type_name(list[Annotated[int, AfterValidator(abs)]]) == "list[int]"
    assert type_name(tuple[float, ...]) == "tuple[float, ...]"
    assert type_name(dict[str, float]) == "dict[str, float]"
    assert type_name(_Inner) == "_Inner"


def test_defaults_as_yaml_writes_them():
    assert default_text(None) == "null"
    assert default_text(True) == "true"
    assert default_text(0.05) == "0.05"
    assert default_text("tcp") == "'tcp'"
    assert default_text((0.0, 0.0, 0.01)) == "[0.0, 0.0, 0.01]"
    assert default_text(_Inner()) == "{gain: 0.5, file: null}"
    assert default_text({"a": [1, 2]}) == "{a: [1, 2]}"
    assert "0x" not in default_text(object())
