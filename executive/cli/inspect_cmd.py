"""``chargehand inspect``: summarise a recording."""

from __future__ import annotations

import argparse
import json


class InspectCommand:
    name = "inspect"
    help = "summarise a run's .rrd recording (states, durations, outcomes, forces)"
    description = ("Read a recording back and print the visited states in order with their\n"
                   "durations and outcomes, peak forces and corrections per state, the final\n"
                   "outcome, and simulated vs wall time.\n\nexamples:\n"
                   "  chargehand run missions/mock_demo.yaml --rrd runs/mock_demo.rrd   # makes a recording\n"
                   "  chargehand inspect runs/mock_demo.rrd\n"
                   "  chargehand inspect runs/mock_demo.rrd --json | jq .phases")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("recording", metavar="RUN.rrd")
        parser.add_argument("--json", action="store_true", help="machine-readable output")

    def run(self, args: argparse.Namespace) -> int:
        from executive.inspect import format_summary, summarize  # loads rerun: only when used

        summary = summarize(args.recording)
        if args.json:
            print(json.dumps(summary.to_dict(), indent=2, default=str))
        else:
            print(format_summary(summary))
        return 0
