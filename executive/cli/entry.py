"""The ``chargehand`` console script.

It installs the signal handlers (:mod:`executive.cli.interrupts`) before importing anything
else, so that Ctrl-C or SIGTERM at any moment of start-up ends cleanly with exit code 3.
"""

from __future__ import annotations

import sys

from executive.cli.interrupts import INTERRUPTS

INTERRUPTS.install()


def main() -> int:
    """Run ``chargehand`` with ``sys.argv`` and return its exit code."""
    from executive.cli.interrupts import Interrupted, final_exit_code

    try:
        from executive.cli.main import main as run_main  # after the handlers are installed

        return final_exit_code(run_main())
    except Interrupted as exc:
        print(f"chargehand: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
