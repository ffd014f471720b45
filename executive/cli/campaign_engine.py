"""``chargehand campaign --engine local|ray [--address ADDR]``: the options, the check that Ray
is installed (before anything runs) and the call into :mod:`executive.campaign.ray_engine`."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any

from executive.campaign.trials import Trial
from executive.cli.interrupts import INTERRUPTS
from executive.errors import ChargehandError


def add_engine_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--engine", choices=("local", "ray"), default="local",
                        help="local: worker processes on this machine (--jobs); ray: one Ray task per trial, on "
                             "a local Ray instance of --jobs CPUs or the cluster at --address (needs "
                             "pip install 'chargehand[ray]')")
    parser.add_argument("--address", metavar="ADDR", help="with --engine ray: the Ray cluster to use, e.g. "
                        "'auto' or ray://head:10001 (default: start a local instance)")


def check_engine(args: argparse.Namespace) -> None:
    """Refuse ``--address`` without ``--engine ray`` and a missing Ray (ChargehandError: exit 2)."""
    if args.address and args.engine != "ray":
        raise ChargehandError("--address: only with --engine ray")
    if args.engine == "ray":
        from executive.campaign.ray_engine import require_ray

        require_ray()


def _stop_level() -> int:
    return min(2, INTERRUPTS.count)


def run_on_ray(args: argparse.Namespace, overrides: Sequence[Any], trials: Sequence[Trial],
               rrd_paths: Sequence[str | None], booked: Callable[[Trial, dict[str, Any], str | None], None]
               ) -> list[dict[str, Any]]:
    """Run ``trials`` with the Ray engine; ``booked`` is called for each row as it ends."""
    from executive.campaign.ray_engine import run_trials

    return run_trials(args.mission, overrides, trials, rrd_paths, booked, _stop_level, address=args.address,
                      jobs=args.jobs, expected_sha256=getattr(args, "mission_sha256", None))
