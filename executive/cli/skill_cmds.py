"""Commands for skill authors: ``chargehand check-skill`` (the contract checks on installed
skills) and ``chargehand new-skill`` (a plugin package skeleton)."""

from __future__ import annotations

import argparse
import keyword
import re
from pathlib import Path

from executive.contract import CheckResult, check_skill
from executive.errors import ChargehandError
from executive.exitcodes import ExitCode
from executive.registry import load_skills

_SKILL_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


class CheckSkillCommand:
    """``chargehand check-skill NAME...``: exit 0 when every named skill passes the contract,
    1 when one fails (every failed check printed), 2 for an unknown skill name."""

    name = "check-skill"
    help = "run the skill contract checks on installed skills (built-in or plugin)"
    description = ("Run the skill contract checks on installed skills: declarations (name,\n"
                   "outcomes, failures, blackboard keys, docstring), the params schema and\n"
                   "contract_example(), the lifecycle on a fresh mock robot (start, tick until\n"
                   "Done, stop twice, the robot at rest) and stop() braking a running motion.\n"
                   "Blocks for the simulated ticks (well under a second per skill).\n\n"
                   "examples:\n  chargehand check-skill move_relative\n"
                   "  chargehand check-skill wait hold force_watchdog\n\n"
                   "exit codes: 0 every skill passes, 1 a check failed, 2 unknown skill")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("names", nargs="+", metavar="NAME", help="skill names (as in 'chargehand skills')")

    def run(self, args: argparse.Namespace) -> int:
        reg = load_skills()
        unknown = [n for n in args.names if n not in reg.entries and n not in reg.broken]
        if unknown:
            reg.get(unknown[0])  # raises RegistryError naming close installed skills
        failed = 0
        for name in args.names:
            if name in reg.broken:
                print(f"{name}: FAILED TO LOAD: {reg.broken[name]}")
                failed += 1
                continue
            results = check_skill(reg.entries[name])
            failed += _report(name, reg.origins.get(name, ""), results)
        return ExitCode.FAILED if failed else 0


def _report(name: str, origin: str, results: list[CheckResult]) -> int:
    """Print one skill's results; 1 when a check failed, else 0."""
    print(f"{name} ({origin})" if origin else name)
    for r in results:
        print(f"  {r.check}: {r.status}")
        for problem in r.problems:
            print(f"    - {problem}")
    bad = [r.check for r in results if r.status == "failed"]
    if bad:
        print(f"{name}: FAILS the skill contract ({', '.join(bad)})\n")
        return 1
    print(f"{name}: passes the skill contract\n")
    return 0


def check_new_skill_name(name: str) -> None:
    """Raise ChargehandError unless ``name`` can be a new skill: lower_case_with_underscores,
    a Python identifier, not a keyword, not an installed skill's name."""
    if not _SKILL_NAME.match(name) or keyword.iskeyword(name):
        raise ChargehandError(f"skill name '{name}': expected a Python identifier in lower_case_with_underscores "
                              "(a letter first, then letters, digits or '_'), not a keyword; e.g. probe_edge")
    installed = load_skills()
    if name in installed.entries or name in installed.broken:
        raise ChargehandError(f"skill name '{name}': a skill of that name is already installed "
                              f"({installed.origins.get(name, 'failed to load')}); choose another name")


class NewSkillCommand:
    """``chargehand new-skill NAME [--dir D]``: writes a plugin package that installs, validates,
    passes the contract and runs on the mock robot as generated."""

    name = "new-skill"
    help = "write a skill plugin package skeleton (pyproject, skill, mission, test)"
    description = ("Write a working skill plugin package to start from: pyproject.toml with the\n"
                   "'chargehand.skills' entry point, the skill module, a mission for the mock\n"
                   "robot and a test. NAME is the skill's name (lower_case_with_underscores,\n"
                   "not an installed skill's); the package goes to D/chargehand-NAME.\n"
                   "See docs/plugins.md.\n\n"
                   "examples:\n  chargehand new-skill probe_edge --dir /tmp/plugins\n"
                   "  then: pip install -e /tmp/plugins/chargehand-probe_edge && chargehand check-skill probe_edge\n\n"
                   "exit codes: 0 written, 2 invalid name or the folder exists")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("skill_name", metavar="NAME", help="the new skill's name, e.g. probe_edge")
        parser.add_argument("--dir", default=".", metavar="D", help="parent folder of the package (default .)")

    def run(self, args: argparse.Namespace) -> int:
        from executive.cli.scaffold import write_plugin

        check_new_skill_name(args.skill_name)
        root = write_plugin(args.skill_name, Path(args.dir))
        print(f"wrote {root}")
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            print(f"  {path.relative_to(root)}")
        print(f"next:\n  pip install -e {root}\n  chargehand check-skill {args.skill_name}\n"
              f"  chargehand run {root / 'missions' / (args.skill_name + '_mock.yaml')} --no-rrd")
        return 0
