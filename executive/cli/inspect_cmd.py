"""``chargehand inspect``: summarise a recording, or compare two."""

from __future__ import annotations

import argparse
import json

from executive.errors import ChargehandError


class InspectCommand:
    name = "inspect"
    help = "summarise a run's .rrd recording (what made it, states, durations, outcomes, forces)"
    description = ("Read a recording back and print what made the run (the mission file and its\n"
                   "SHA-256, the version, backend and settings, seed, rate, --set overrides), the visited\n"
                   "states in order with their durations and outcomes, peak forces and corrections per\n"
                   "state, the final outcome, and simulated vs wall time.\n\nexamples:\n"
                   "  chargehand run missions/mock_demo.yaml --rrd runs/mock_demo.rrd   # makes a recording\n"
                   "  chargehand inspect runs/mock_demo.rrd\n"
                   "  chargehand inspect runs/mock_demo.rrd --json | jq .phases\n"
                   "\n"
                   "inspect --compare A.rrd B.rrd puts two runs side by side (e.g. two seeds, or a run\n"
                   "before and after a --set change): duration A, B, B/A, outcomes, peak |F| per state.\n\n"
                   "exit codes: 0 read, 2 a file is missing or not a readable chargehand recording")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("recording", metavar="RUN.rrd", nargs="?")
        parser.add_argument("--compare", nargs=2, metavar=("A.rrd", "B.rrd"),
                            help="two runs side by side: duration A, B, B/A, outcomes, peak |F| per state")
        parser.add_argument("--json", action="store_true", help="machine-readable output")

    def run(self, args: argparse.Namespace) -> int:
        """Read the recording(s) (blocks while reading: ~0.1-2 s per file) and print; 0 or raises."""
        from executive.inspect import compare_dict, format_compare, format_summary, summarize  # loads rerun

        if args.compare:
            if args.recording:
                raise ChargehandError(f"inspect: expected either RUN.rrd or --compare A.rrd B.rrd, "
                                      f"found both ({args.recording} and --compare)")
            a, b = (summarize(path) for path in args.compare)
            print(json.dumps(compare_dict(a, b), indent=2, default=str) if args.json else format_compare(a, b))
            return 0
        if not args.recording:
            raise ChargehandError("inspect: expected RUN.rrd or --compare A.rrd B.rrd, found neither")
        summary = summarize(args.recording)
        if args.json:
            print(json.dumps(summary.to_dict(), indent=2, default=str))
        else:
            print(format_summary(summary))
        return 0
