"""JSON Schema of mission files, generated from the same models the loader validates with.

Editors (VS Code's YAML extension, ...) use it for completion and inline checks:
``chargehand schema > mission.schema.json`` and add
``# yaml-language-server: $schema=mission.schema.json`` at the top of a mission.
Skill parameters and backend settings come from the installed skills' and backends' own
models, so the schema knows every parameter, its type, unit and range.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel
from pydantic.json_schema import models_json_schema

from executive.mission import MissionSpec, ParallelSpec, SequenceSpec, SkillStateSpec
from executive.registry import Registry

SCHEMA_ID = "https://chargehand.invalid/mission.schema.json"


def _ref(name: str) -> dict[str, str]:
    return {"$ref": f"#/$defs/{name}"}


def mission_schema(skills: Registry[Any], backends: Registry[Any] | None = None) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) for mission files with these skills and backends."""
    models: list[type[BaseModel]] = [MissionSpec, SkillStateSpec, SequenceSpec, ParallelSpec]
    skill_models = {name: cls.Params for name, cls in sorted(skills.entries.items())}
    backend_models = {name: f.settings_model for name, f in sorted((backends.entries if backends else {}).items())}
    all_models = models + list(skill_models.values()) + list(backend_models.values())
    unique = list(dict.fromkeys(all_models))
    keys, top = models_json_schema([(m, "validation") for m in unique], ref_template="#/$defs/{model}")
    defs: dict[str, Any] = top["$defs"]

    def name_of(model: type[BaseModel]) -> str:
        return keys[(model, "validation")]["$ref"].rsplit("/", 1)[-1]

    mission = defs[name_of(MissionSpec)]
    mission["properties"]["root"] = {**_ref(name_of(SequenceSpec)), "description": "the root sequence state"}
    mission["patternProperties"] = {"^x-": {"description": "extension field, ignored (e.g. YAML anchors)"}}
    state_any = {"oneOf": [_ref(name_of(SkillStateSpec)), _ref(name_of(SequenceSpec)), _ref(name_of(ParallelSpec))]}
    defs["State"] = state_any
    for model, key in ((SequenceSpec, "states"), (ParallelSpec, "parallel")):
        prop = defs[name_of(model)]["properties"][key]
        defs[name_of(model)]["properties"][key] = {
            "type": "object", "minProperties": 1, "additionalProperties": _ref("State"),
            "propertyNames": {"pattern": "^[a-z][a-z0-9_]*$"}, "description": prop.get("description", "")}
    skill_state = defs[name_of(SkillStateSpec)]
    if skill_models:
        skill_state["properties"]["skill"]["enum"] = list(skill_models)
        skill_state["allOf"] = [
            {"if": {"properties": {"skill": {"const": name}}, "required": ["skill"]},
             "then": {"properties": {"params": _ref(name_of(model))}}}
            for name, model in skill_models.items()]
    robot = defs["RobotSpec"]
    if backend_models:
        robot["properties"]["backend"]["enum"] = list(backend_models)
        robot["properties"]["settings"] = {
            "type": "object", "additionalProperties": False,
            "description": "settings per backend name",
            "properties": {name: _ref(name_of(model)) for name, model in backend_models.items()}}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": SCHEMA_ID,
            "title": "chargehand mission", **_ref(name_of(MissionSpec)), "$defs": defs}
