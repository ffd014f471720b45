"""``--faults NAME[:key=value,...],...`` for ``chargehand run`` and ``campaign``: parse, check
against the mission (exit 2 before anything moves), load the mission with the faults' overrides."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from executive.faults import ResolvedFault, check_faults, load_faults, parse_faults, resolve_faults
from executive.load import CheckedMission, load_mission
from executive.registry import Registry, load_backends, load_skills


def add_fault_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--faults", action="append", default=[], metavar="NAME[:K=V,...],...",
                        help="inject named faults (repeatable), e.g. --faults camera_blackout or "
                             "--faults ft_spike:start_s=15,force_n=130; 'chargehand faults' lists them")


def load_with_faults(path: str, overrides: Sequence[str | tuple[str, str]], fault_texts: Sequence[str],
                     skills: Registry[Any] | None = None, backends: Registry[Any] | None = None
                     ) -> tuple[CheckedMission, list[ResolvedFault]]:
    """The checked mission with the faults' overrides applied, and the checked faults. Raises
    MissionError or ChargehandError (exit 2) naming the file, the ``--set`` or the fault."""
    skills = skills if skills is not None else load_skills()
    backends = backends if backends is not None else load_backends()
    mission = load_mission(path, skills, backends, overrides)
    specs = parse_faults(fault_texts)
    if not specs:
        return mission, []
    faults = resolve_faults(specs, load_faults(), mission.spec.robot.backend)
    extra = [o for f in faults for o in f.overrides()]
    if extra:
        mission = load_mission(path, skills, backends, [*overrides, *extra])
    check_faults(faults, mission)
    return mission, faults


class FaultsCommand:
    name = "faults"
    help = "list installed fault injections with their parameters (for --faults)"
    description = ("List every fault found through the 'chargehand.faults' entry points, with the\n"
                   "backends it works on, its parameters and defaults, and what it injects.\n\n"
                   "examples:\n  chargehand faults\n"
                   "  chargehand run missions/ev_charging.yaml --faults ft_spike:force_n=130\n"
                   "  chargehand campaign missions/ev_charging.yaml --seeds 0:3 --faults camera_blackout,cover_jammed")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        pass

    def run(self, args: argparse.Namespace) -> int:
        from executive.faults import describe_faults

        registry = load_faults()
        for line in describe_faults(registry):
            print(line)
        for name, reason in sorted(registry.broken.items()):
            print(f"{name}: failed to load: {reason}")
        return 0
