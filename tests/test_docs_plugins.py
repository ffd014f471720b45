"""The plugin guide (docs/plugins.md) names only what exists: every ``module.name``,
``Class.member``, ``ctx.x`` and identifier it puts in backticks resolves in the code; its
python blocks run and the skills they define pass the contract; its command lines parse with
the real parser and name existing files; its entry point is the example plugin's."""

from __future__ import annotations

import importlib
import inspect
import re
import shlex
import sys
from pathlib import Path
from typing import Any

import pytest

from executive import blackboard, contract, mission, params, registry, skill, telemetry
from executive.cli.main import build_parser
from hardware import errors as hw_errors
from hardware import interface

REPO = Path(__file__).resolve().parents[1]
GUIDE_PATH = REPO / "docs/plugins.md"
GUIDE = GUIDE_PATH.read_text()
EXAMPLE = REPO / "docs/examples/spiral_plugin"
PACKAGES = ("executive", "hardware", "skills", "perception", "chargehand_spiral", "pydantic", "time")

PROSE = re.sub(r"```.*?```", "", GUIDE, flags=re.S)
SPANS = sorted({s.strip() for s in re.findall(r"`([^`\n]+)`", PROSE)})


def _spiral() -> Any:
    sys.path.insert(0, str(EXAMPLE))
    try:
        return importlib.import_module("chargehand_spiral.skill")
    finally:
        sys.path.remove(str(EXAMPLE))


SPIRAL = _spiral()
NAMESPACE: dict[str, Any] = {}
for _module in (skill, params, telemetry, blackboard, mission, interface, hw_errors, contract, SPIRAL):
    NAMESPACE.update({k: v for k, v in vars(_module).items() if not k.startswith("_")})
NAMESPACE["tm"] = telemetry
CONTEXT_TYPES = {"robot": interface.Robot, "blackboard": blackboard.BlackboardView, "limits": mission.LimitsSpec}
"""What the ``SkillContext`` attributes are, to resolve ``ctx.robot.state()`` and the like."""
NAMESPACE.update({"limits": mission.LimitsSpec, "self": skill.Skill(skill.NoParams())})


def _member(obj: Any, name: str) -> Any:
    """``obj.name``, also for dataclass and pydantic fields without a class-level default."""
    if hasattr(obj, name):
        return getattr(obj, name)
    for fields in (getattr(obj, "__dataclass_fields__", None), getattr(obj, "model_fields", None),
                   getattr(obj, "__annotations__", None)):
        if fields and name in fields:
            return CONTEXT_TYPES.get(name, object)
    raise AttributeError(f"{obj!r} has no member '{name}'")


def _resolve_dotted(path: str) -> Any:
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for name in parts[i:]:
            obj = _member(obj, name)
        return obj
    raise ImportError(f"no module in '{path}'")


def _attribute_names() -> set[str]:
    """Every attribute and field name of the classes a skill author meets."""
    names: set[str] = set()
    for obj in NAMESPACE.values():
        if isinstance(obj, type):
            names |= set(dir(obj)) | set(getattr(obj, "__dataclass_fields__", {}))
            names |= set(getattr(obj, "model_fields", {}))
            names |= {obj.name} if issubclass(obj, skill.Skill) else set()
    for method in vars(interface.Robot).values():
        if callable(method):
            names |= set(inspect.signature(method).parameters)
    return names


ATTRIBUTES = _attribute_names()
WORDS = {  # backticked words that are mission keys, outcomes, levels, entity paths or values, not code
    "failed", "found", "not_found", "contact", "no_contact", "succeeded", "mock", "sim", "ur", "debug", "info",
    "warning", "error", "hardware", "tick", "declarations", "params", "lifecycle", "stop_brakes", "ctx",
    "skill:", "blackboard:", "None", "True", "False", "Fz < 0", "N", "gt", "ge", "lt", "le", "min_length",
}
FILE = re.compile(r"[\w./-]+\.(yaml|toml|py|md)")


def _check(span: str) -> None:
    """Raise when ``span`` names something that does not exist."""
    if FILE.fullmatch(span):
        assert (EXAMPLE / span).exists() or (REPO / span).exists(), f"no file {span}"
        return
    call = re.fullmatch(r"([A-Za-z_][\w.]*)(\(.*\)|\[.*\])?( = .*)?", span)
    if call is None or span in WORDS or re.fullmatch(r"[a-z]+2[a-z]+", call.group(1)):
        return  # an expression, text or a frame-named transform (``port2base``), not a name
    name = call.group(1)
    head, _, rest = name.partition(".")
    if head == "chargehand":
        assert name in {registry.SKILLS_GROUP, registry.BACKENDS_GROUP, registry.COMMANDS_GROUP}, name
    elif head in PACKAGES and rest:
        _resolve_dotted(name)
    elif head == "ctx":
        obj: Any = skill.SkillContext
        for part in rest.split(".") if rest else []:
            obj = CONTEXT_TYPES.get(part) if obj is skill.SkillContext and part in CONTEXT_TYPES else _member(obj, part)
    elif rest and head in NAMESPACE:
        obj = NAMESPACE[head]
        for part in rest.split("."):
            obj = _member(obj, part)
    elif rest:
        raise NameError(f"'{head}' in `{span}` is not a class or module of the plugin API")
    elif head not in NAMESPACE and head not in ATTRIBUTES and head not in WORDS and head != "__init__":
        if re.fullmatch(r"[A-Za-z_]\w*", head) and not re.fullmatch(r"[a-z]+", head):
            raise NameError(f"`{span}`: '{head}' is not in the plugin API")


def test_the_guide_references_a_lot_of_the_api():
    assert len(SPANS) > 150
    for must in ("Robot.move_linear", "Robot.move_velocity", "Robot.stop", "Robot.zero_ft", "Robot.state()",
                 "RobotState.stop_cause", "RobotState.stop_reason", "executive.params.param",
                 "Skill.contract_example()", "Skill.guarded_motions(params)", "Skill.check_params(params, limits)",
                 "Skill.blackboard_reads", "executive.telemetry.Scalars", "ctx.publish(record)"):
        assert any(s.startswith(must) for s in SPANS), must


@pytest.mark.parametrize("span", SPANS)
def test_every_name_exists(span: str):
    _check(span)


def test_the_checker_catches_a_wrong_name():
    for wrong in ("Robot.move_circular(pose)", "executive.skill.Skil", "ctx.robot.statee()", "RobotState.stop_why",
                  "executive.telemetry.Arrow3D", "Robott.stop()", "guarded_motion_list"):
        with pytest.raises((AttributeError, ImportError, NameError)):
            _check(wrong)


BLOCKS = re.findall(r"```python\n(.*?)```", GUIDE, re.S)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_python_blocks_run_and_their_skills_pass_the_contract(index: int):
    namespace: dict[str, Any] = {"__name__": f"plugins_md_block_{index}"}
    exec(compile(BLOCKS[index], f"docs/plugins.md[python block {index}]", "exec"), namespace)
    skills = [v for v in namespace.values() if isinstance(v, type) and issubclass(v, skill.Skill)
              and v is not skill.Skill and "tick" in vars(v)]
    for cls in skills:
        failed = [r for r in contract.check_skill(cls) if r.status == "failed"]
        assert failed == [], failed


def test_there_are_python_blocks():
    assert len(BLOCKS) >= 4


COMMANDS = [line.strip().split("  #")[0].strip() for line in GUIDE.splitlines() if line.startswith("    chargehand ")]
OUTPUT_OPTIONS = {"--rrd", "-o", "--output", "--dir"}


@pytest.mark.parametrize("line", COMMANDS)
def test_command_lines_parse_and_name_existing_files(line: str):
    argv = shlex.split(line)[1:]
    build_parser().parse_args(argv)  # argparse exits (failing the test) on a wrong option
    for before, arg in zip(["", *argv], argv, strict=False):
        if before not in OUTPUT_OPTIONS and "/" in arg and not arg.startswith(("-", "runs/")):
            assert (REPO / arg).exists(), f"{line}: no file {arg}"


def test_the_pip_lines_name_the_example_or_a_generated_skeleton():
    generated = set()
    for line in re.findall(r"chargehand new-skill (\w+) --dir (\S+)", GUIDE):
        generated.add(f"{line[1]}/chargehand-{line[0]}")
    pip = [line.split("  #")[0].split() for line in GUIDE.splitlines() if line.startswith("    pip install")]
    assert len(pip) >= 2
    for parts in pip:
        assert (REPO / parts[-1]).is_dir() or parts[-1] in generated, parts


def test_the_entry_point_block_is_the_examples():
    block = re.search(r"```toml\n(.*?)```", GUIDE, re.S)
    assert block is not None
    assert block.group(1).strip() in (EXAMPLE / "pyproject.toml").read_text()
