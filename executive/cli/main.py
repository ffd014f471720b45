"""``chargehand`` entry point: built-in subcommands plus plugin ones.

A subcommand is an object with ``name``, ``help`` (one line), ``description`` (with
examples), ``configure(parser)`` and ``run(args) -> int``. Plugins add subcommands through
the entry-point group ``chargehand.commands`` (perception tools, calibration, campaigns).

Exit codes: 0 success, 1 the mission or operation failed, 2 invalid input, 3 preempted,
4 hardware fault.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import Any

from executive.errors import ChargehandError, MissionError
from executive.exitcodes import ExitCode
from executive.registry import load_commands

EXIT_INVALID = ExitCode.INVALID_INPUT


class _BrokenCommand:
    """Stands in for a plugin command that failed to import, and says why."""

    def __init__(self, name: str, reason: str) -> None:
        self.name = name
        self.help = f"(failed to load: {reason[:60]})"
        self.description = f"The command '{name}' is installed but failed to load:\n  {reason}"
        self.reason = reason

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("rest", nargs=argparse.REMAINDER)

    def run(self, args: argparse.Namespace) -> int:
        print(f"chargehand: command '{self.name}' failed to load: {self.reason}", file=sys.stderr)
        return EXIT_INVALID


def builtin_commands() -> list[Any]:
    from executive.cli.campaign_cmd import CampaignCommand
    from executive.cli.commands import GraphCommand, SchemaCommand, SkillsCommand, ValidateCommand
    from executive.cli.fault_args import FaultsCommand
    from executive.cli.inspect_cmd import InspectCommand
    from executive.cli.run_cmd import RunCommand
    from executive.cli.skill_cmds import CheckSkillCommand, NewSkillCommand

    return [RunCommand(), ValidateCommand(), InspectCommand(), CampaignCommand(), SkillsCommand(), GraphCommand(),
            SchemaCommand(), CheckSkillCommand(), NewSkillCommand(), FaultsCommand()]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="chargehand",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run, check and inspect force-guided insertion missions.",
        epilog="examples:\n"
               "  chargehand run missions/ev_charging.yaml --seed 3\n"
               "  chargehand validate missions/*.yaml\n"
               "  chargehand run missions/mock_demo.yaml --rrd runs/mock_demo.rrd\n"
               "  chargehand inspect runs/mock_demo.rrd\n"
               "  chargehand skills\n"
               "exit codes: 0 succeeded, 1 failed, 2 invalid input, 3 preempted, 4 hardware fault")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    commands = builtin_commands()
    plugins = load_commands()
    names = {c.name for c in commands}
    for name, cls in plugins.entries.items():
        if name in names:
            continue
        try:
            commands.append(cls())
        except Exception as exc:
            commands.append(_BrokenCommand(name, f"{type(exc).__name__}: {exc}"))
    for name, reason in plugins.broken.items():
        commands.append(_BrokenCommand(name, reason))
    for cmd in commands:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        cmd.configure(p)
        p.set_defaults(_command=cmd)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    command = getattr(args, "_command", None)
    if command is None:
        parser.print_help()
        return EXIT_INVALID
    try:
        return int(command.run(args))
    except MissionError as exc:
        for diag in exc.diagnostics:
            print(diag, file=sys.stderr)
        n = len(exc.diagnostics)
        print(f"chargehand: {n} problem{'s' if n != 1 else ''} found; nothing was run", file=sys.stderr)
        return EXIT_INVALID
    except ChargehandError as exc:
        print(f"chargehand: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        print("chargehand: interrupted", file=sys.stderr)
        return ExitCode.PREEMPTED
    except BrokenPipeError:  # output piped into e.g. `head`: stop writing, no traceback
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
