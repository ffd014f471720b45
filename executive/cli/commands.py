"""Small built-in subcommands: validate, skills, graph, schema."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any

from executive.errors import ChargehandError, MissionError
from executive.exitcodes import ExitCode
from executive.load import load_mission
from executive.params import describe_params
from executive.registry import load_backends, load_skills


def _write(path: str, text: str) -> None:
    """Write an output file; an unwritable path is invalid input, not a traceback."""
    try:
        Path(path).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ChargehandError(f"-o {path}: cannot write: {exc.strerror}") from None


def add_override_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                        help="override a value, validated like the file (repeatable), e.g. "
                             "--set limits.max_force_n=120 --set approach.params.speed_mps=0.05")
    parser.add_argument("--backend", help="run on this backend instead of robot.backend (mock, sim, ur)")
    parser.add_argument("--preset", metavar="NAME", help="the simulated cell's conditions preset, e.g. field (the "
                        "same as --set robot.settings.sim.field.preset=NAME; a --set of one field value wins)")


def overrides_of(args: argparse.Namespace) -> list[str | tuple[str, str]]:
    """``--preset``, then ``--set`` values, then ``--backend``, as overrides that messages name as
    given on the command line."""
    out: list[str | tuple[str, str]] = []
    if getattr(args, "preset", None):
        out.append((f"--preset {args.preset}", f"robot.settings.sim.field.preset={args.preset}"))
    out.extend(args.overrides)
    if getattr(args, "backend", None):
        out.append((f"--backend {args.backend}", f"robot.backend={args.backend}"))
    return out


class ValidateCommand:
    name = "validate"
    help = "check mission files without running them"
    description = ("Check one or more mission files: YAML, keys, skills and their parameters,\n"
                   "outcome wiring, reachability, blackboard data flow. Every problem is\n"
                   "reported as FILE:LINE:COL: message.\n\n"
                   "examples:\n  chargehand validate missions/ev_charging.yaml\n"
                   "  chargehand validate missions/*.yaml --set limits.max_force_n=120")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("missions", nargs="+", metavar="MISSION.yaml")
        add_override_args(parser)

    def run(self, args: argparse.Namespace) -> int:
        skills, backends = load_skills(), load_backends()
        problems = 0
        for path in args.missions:
            try:
                mission = load_mission(path, skills, backends, overrides_of(args))
            except MissionError as exc:
                for diag in exc.diagnostics:
                    print(diag, file=sys.stderr)
                problems += len(exc.diagnostics)
                continue
            states = sum(1 for _ in mission.root.walk()) - 1
            used = sorted({n.spec.skill for n in mission.root.leaves()})
            print(f"{path}: ok: mission '{mission.name}', {states} states, skills: {', '.join(used)}")
        if problems:
            print(f"chargehand: {problems} problem{'s' if problems != 1 else ''} found", file=sys.stderr)
            return ExitCode.INVALID_INPUT
        return 0


class SkillsCommand:
    name = "skills"
    help = "list installed skills with their parameters, outcomes and blackboard keys"
    description = ("List every skill found through the 'chargehand.skills' entry points,\n"
                   "built-in or from plugins, with parameters (type, unit, default, range),\n"
                   "outcomes and blackboard keys. Skills that fail to import are listed with\n"
                   "the reason.\n\nexamples:\n  chargehand skills\n  chargehand skills touch_cover\n"
                   "  chargehand skills --json")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("names", nargs="*", help="only these skills")
        parser.add_argument("--json", action="store_true", help="machine-readable output")

    def run(self, args: argparse.Namespace) -> int:
        reg = load_skills()
        names = args.names or sorted(set(reg.entries) | set(reg.broken))
        unknown = [n for n in names if n not in reg.entries and n not in reg.broken]
        if unknown:
            raise ChargehandError(f"unknown skill(s): {', '.join(unknown)}; installed: "
                                  f"{', '.join(sorted(reg.entries))}")
        out = []
        for name in names:
            if name in reg.broken:
                out.append({"name": name, "error": reg.broken[name]})
                continue
            cls = reg.entries[name]
            out.append({"name": name, "summary": cls.summary(), "origin": reg.origins.get(name, ""),
                        "outcomes": list(cls.all_outcomes()), "reads": list(cls.reads),
                        "writes": list(cls.writes),
                        "params": [p.__dict__ for p in describe_params(cls.Params)]})
        if args.json:
            print(json.dumps(out, indent=2))
            return 0
        for item in out:
            if "error" in item:
                print(f"{item['name']}: FAILED TO LOAD: {item['error']}\n")
                continue
            print(f"{item['name']}: {item['summary']}")
            print(f"  from: {item['origin']}")
            print(f"  outcomes: {', '.join(item['outcomes'])}")
            if item["reads"] or item["writes"]:
                reads, writes = ", ".join(item["reads"]) or "-", ", ".join(item["writes"]) or "-"
                print(f"  blackboard: reads {reads}; writes {writes}")
            for p in item["params"]:
                unit = f" [{p['unit']}]" if p["unit"] else ""
                default = "required" if p["required"] else f"default {p['default']}"
                cons = f", {p['constraints']}" if p["constraints"] else ""
                doc = f": {p['doc']}" if p["doc"] else ""
                print(f"  - {p['name']} ({p['type']}{unit}, {default}{cons}){doc}")
            print()
        return 1 if any("error" in i for i in out) and args.names else 0


class _DummyHooks:
    def entered(self, uid: str) -> None: ...
    def exited(self, uid: str) -> None: ...
    def can_retry(self, uid: str) -> bool: return True
    def final_entered(self, chart_id: str) -> None: ...


class GraphCommand:
    name = "graph"
    help = "draw a mission's statechart (mermaid, dot or svg)"
    description = ("Compile a mission and draw its statechart.\n\nexamples:\n"
                   "  chargehand graph missions/ev_charging.yaml --format mermaid\n"
                   "  chargehand graph missions/ev_charging.yaml --format svg -o ev.svg   "
                   "(needs Graphviz's 'dot')")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("mission", metavar="MISSION.yaml")
        parser.add_argument("--format", choices=["mermaid", "dot", "svg"], default="mermaid")
        parser.add_argument("-o", "--output", help="write here instead of standard output")
        add_override_args(parser)

    def run(self, args: argparse.Namespace) -> int:
        from statemachine.contrib.diagram.formatter import formatter

        from executive.compile import compile_mission

        mission = load_mission(args.mission, load_skills(), load_backends(), overrides_of(args))
        compiled = compile_mission(mission, _DummyHooks())
        if args.format == "svg" and shutil.which("dot") is None:
            raise ChargehandError("--format svg needs Graphviz's 'dot' program on PATH "
                                  "(e.g. 'apt install graphviz'); use --format mermaid or dot")
        text = formatter.render(compiled.chart_cls, args.format)
        if args.output:
            _write(args.output, text)
            print(f"wrote {args.output}")
        else:
            sys.stdout.write(text if text.endswith("\n") else text + "\n")
        return 0


class SchemaCommand:
    name = "schema"
    help = "print the JSON Schema of mission files (for editor completion)"
    description = ("Print a JSON Schema for mission files, including every installed skill's\n"
                   "parameters and every backend's settings.\n\nexamples:\n"
                   "  chargehand schema > mission.schema.json\n"
                   "  then add '# yaml-language-server: $schema=mission.schema.json' to a mission")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("-o", "--output", help="write here instead of standard output")

    def run(self, args: argparse.Namespace) -> int:
        from executive.schema import mission_schema

        schema: Any = mission_schema(load_skills(), load_backends())
        text = json.dumps(schema, indent=2)
        if args.output:
            _write(args.output, text + "\n")
        else:
            print(text)
        return 0
