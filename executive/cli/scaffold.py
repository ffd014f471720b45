"""The skill plugin skeleton ``chargehand new-skill`` writes: a package that installs, passes the
contract checks and runs on the mock robot as generated (a guarded probe along the tool axis)."""

from __future__ import annotations

from pathlib import Path

from executive.errors import ChargehandError

_PYPROJECT = '''\
# A chargehand skill plugin (docs/plugins.md in chargehand explains every part).
#   pip install -e .            then: chargehand skills {name}; chargehand check-skill {name}
[build-system]
requires = ["setuptools>=64"]
build-backend = "setuptools.build_meta"

[project]
name = "chargehand-{name}"
version = "0.1.0"
description = "chargehand skill plugin: {name}"
requires-python = ">=3.11"
dependencies = ["chargehand"]

[project.entry-points."chargehand.skills"]
{name} = "{package}.skill:{cls}"

[tool.setuptools]
packages = ["{package}"]
'''

_INIT = '''\
"""chargehand skill plugin: the ``{name}`` skill."""
'''

_SKILL = '''\
"""``{name}``: move along the tool axis until the force passes a threshold ('contact') or the
distance is covered ('no_contact'). Replace the body with your skill; keep the hooks short.

Frames: the offset is along the TCP z axis at start (the tool axis); poses in ``base``, metres.
Every hook returns at once (the robot's commands are non-blocking).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel

from executive.params import AccelMps2, DistanceM, ForceN, SpeedMps, param
from executive.skill import RUNNING, Done, GuardedMotion, Skill, SkillContext, SkillParams, Status
from hardware.interface import MotionStatus, StopCause


class {cls}Params(SkillParams):
    distance_m: DistanceM = param(doc="how far to move along the tool axis")
    speed_mps: SpeedMps = param(0.01, doc="TCP speed")
    accel_mps2: AccelMps2 = param(0.5, doc="TCP acceleration")
    force_threshold_n: ForceN = param(5.0, doc="contact when |F| passes this")


class {cls}(Skill[{cls}Params]):
    """Move along the tool axis until contact ('contact') or the distance is covered
    ('no_contact')."""

    name = "{name}"
    Params = {cls}Params
    outcomes = ("contact", "no_contact")
    failures = ("no_contact",)
    writes = ("{name}_contact2base",)

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        return {{"distance_m": 0.01, "speed_mps": 0.02}}, {{}}

    @classmethod
    def guarded_motions(cls, params: BaseModel) -> list[GuardedMotion]:
        assert isinstance(params, {cls}Params)
        return [GuardedMotion(params.speed_mps, params.force_threshold_n, "hardware", "speed_mps",
                              travel_m=params.distance_m)]

    def start(self, ctx: SkillContext) -> None:
        p = self.params
        target = ctx.robot.state().tcp2base.copy()
        target[:3, 3] += target[:3, 2] * p.distance_m  # along the tool axis
        ctx.robot.move_linear(target, p.speed_mps, p.accel_mps2, stop_on_force_n=p.force_threshold_n)

    def tick(self, ctx: SkillContext) -> Status:
        state = ctx.robot.state()
        if state.motion is MotionStatus.DONE:
            return Done("no_contact", f"no contact within {{self.params.distance_m * 1000:.1f}} mm")
        if state.motion is MotionStatus.STOPPED and state.stop_cause is StopCause.FORCE_GUARD:
            ctx.blackboard["{name}_contact2base"] = state.tcp2base.copy()
            force_n = float(np.linalg.norm(state.wrench_tcp[:3]))
            return Done("contact", f"|F| = {{force_n:.1f}} N ({{state.stop_reason}})")
        if state.motion in (MotionStatus.STOPPED, MotionStatus.PROTECTIVE_STOP):
            return Done("failed", state.stop_reason or f"the robot stopped ({{state.motion.value}})")
        return RUNNING

    def stop(self, ctx: SkillContext) -> None:
        if ctx.robot.state().motion is MotionStatus.MOVING:
            ctx.robot.stop()
'''

_MISSION = '''\
# {name} on the kinematic mock robot against a virtual wall 30 mm ahead of the tool.
#   chargehand run missions/{name}_mock.yaml --backend mock --no-rrd
name: {name}_mock
version: 1
robot:
  backend: mock
  settings:
    mock:
      wall: {{point_m: [0.45, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], stiffness_npm: 20000}}
root:
  outcomes: [succeeded, failed]
  states:
    probe:
      skill: {name}
      params: {{distance_m: 0.05, speed_mps: 0.01, force_threshold_n: 4.0}}
      timeout_s: 10
      on: {{contact: back_off, no_contact: failed}}
    back_off:
      skill: move_relative
      params: {{offset_m: [0, 0, -0.02]}}
      on: {{succeeded: succeeded, contact: failed}}
'''

_TEST = '''\
"""The plugin is installed, passes the skill contract and its mission runs on the mock."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from executive.contract import check_skill
from executive.registry import load_skills

HERE = Path(__file__).resolve().parents[1]
CHARGEHAND = Path(sys.executable).parent / "chargehand"


def test_{name}_passes_the_skill_contract():
    results = check_skill(load_skills().get("{name}"))
    assert [r for r in results if r.status == "failed"] == []


def test_the_mission_runs_on_the_mock():
    proc = subprocess.run([str(CHARGEHAND), "run", str(HERE / "missions" / "{name}_mock.yaml"), "--no-rrd"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
'''

_README = '''\
# chargehand-{name}

A chargehand skill plugin, generated by `chargehand new-skill {name}`.

    pip install -e .
    chargehand skills {name}
    chargehand check-skill {name}
    chargehand run missions/{name}_mock.yaml --no-rrd
    pytest tests

`chargehand`'s `docs/plugins.md` explains the lifecycle, params, blackboard, robot and telemetry.
'''


def _class_name(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_") if part) or "Skill"


def plugin_files(name: str) -> dict[str, str]:
    """Relative path -> text of every file of the skeleton for skill ``name`` (a valid skill
    name: see :func:`executive.cli.skill_cmds.check_new_skill_name`)."""
    package = f"chargehand_{name}"
    values = {"name": name, "package": package, "cls": _class_name(name)}
    return {"pyproject.toml": _PYPROJECT.format(**values), "README.md": _README.format(**values),
            f"{package}/__init__.py": _INIT.format(**values), f"{package}/skill.py": _SKILL.format(**values),
            f"missions/{name}_mock.yaml": _MISSION.format(**values), f"tests/test_{name}.py": _TEST.format(**values)}


def write_plugin(name: str, parent: Path) -> Path:
    """Write the skeleton to ``parent/chargehand-<name>`` and return that folder. Raises
    ChargehandError (nothing written) when it exists or cannot be written."""
    root = parent / f"chargehand-{name}"
    if root.exists():
        raise ChargehandError(f"--dir {parent}: {root} already exists; remove it or choose another --dir")
    try:
        for rel, text in plugin_files(name).items():
            path = root / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ChargehandError(f"--dir {parent}: cannot write {root}: {exc.strerror}") from None
    return root
