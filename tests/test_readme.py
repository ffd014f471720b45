"""Every example in the README works: each `chargehand` command line parses with the real
parser, each mission it names is valid with its overrides, the mission example is valid,
and the plugin example passes the skill contract on the mock robot."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
import yaml

from executive.cli.main import build_parser
from executive.load import load_mission, load_mission_text
from executive.registry import load_backends, load_skills

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()


def command_lines() -> list[str]:
    """``chargehand ...`` lines of the README's indented code blocks (comments dropped)."""
    out = []
    for line in README.splitlines():
        if line.startswith("    chargehand "):
            text = line.strip().split("  #")[0].split(" > ")[0].strip()
            out.append(text)
    return out


LINES = command_lines()


def test_the_readme_shows_the_two_commands():
    assert "make demo" in README and "make test" in README
    assert len(LINES) >= 15


@pytest.mark.parametrize("line", LINES)
def test_every_command_line_parses_and_its_mission_is_valid(line: str):
    argv = shlex.split(line)[1:]
    parser = build_parser()
    if argv == ["--help"]:
        return
    args = parser.parse_args(argv)  # argparse exits (failing the test) on a wrong option
    mission = getattr(args, "mission", None) or (getattr(args, "missions", None) or [None])[0]
    if mission is not None:
        overrides = list(getattr(args, "overrides", []))
        if getattr(args, "backend", None):
            overrides.append(f"robot.backend={args.backend}")
        if getattr(args, "host", None):  # as `chargehand run` does
            overrides.append(f"robot.settings.ur.host={args.host}")
        load_mission(REPO / mission, load_skills(), load_backends(), overrides)


def test_the_mission_example_is_valid_and_is_the_mock_demo():
    block = re.search(r"```yaml\n(.*?)```", README, re.S)
    assert block is not None
    text = block.group(1)
    mission = load_mission_text(text, "README.md", load_skills(), load_backends())
    shipped = yaml.safe_load((REPO / "missions/mock_demo.yaml").read_text())
    assert mission.name == shipped["name"]
    assert set(mission.root.children) == set(shipped["root"]["states"])


def test_the_plugin_example_is_a_working_skill():
    code = re.search(r"```python\n(.*?)```", README, re.S)
    assert code is not None
    namespace: dict = {}
    exec(compile(code.group(1), "README.md", "exec"), namespace)
    push = namespace["Push"]
    from executive.blackboard import Blackboard
    from executive.mission import LimitsSpec
    from executive.skill import Done, SkillContext
    from skills.backends.mock import MockBackendFactory, MockSettings, WallSettings

    wall = WallSettings(point_m=(0.47, 0.0, 0.0), normal=(-1.0, 0.0, 0.0))
    backend = MockBackendFactory().create(MockSettings(wall=wall), LimitsSpec(), seed=0)
    ctx = SkillContext(robot=backend.robot, blackboard=Blackboard().view("push", frozenset(), frozenset()),
                       limits=LimitsSpec(), state_path="push", now_s=lambda: 0.0, log=lambda *a: None,
                       publish=lambda r: None)
    skill = push(push.Params())
    skill.start(ctx)
    status = None
    for _ in range(2000):
        status = skill.tick(ctx)
        if isinstance(status, Done):
            break
        backend.step(0.008)
    skill.stop(ctx)
    assert isinstance(status, Done) and status.outcome == "reached"
