"""``--faults NAME[:key=value,...],...`` for ``chargehand run`` and ``campaign``: parse, check
against the mission (exit 2 before anything moves), load the mission with the faults' overrides."""

from __future__ import annotations

import argparse

from executive.faults import load_faults


def add_fault_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--faults", action="append", default=[], metavar="NAME[:K=V,...],...",
                        help="inject named faults (repeatable), e.g. --faults camera_blackout or "
                             "--faults ft_spike:start_s=15,force_n=130; 'chargehand faults' lists them")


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
