"""The ``chargehand`` console script.

It installs the signal handlers (:mod:`executive.cli.interrupts`) before importing anything
else, so that Ctrl-C or SIGTERM at any moment of start-up ends cleanly with exit code 3.
"""

from __future__ import annotations

import sys

from executive.cli.interrupts import INTERRUPTS

INTERRUPTS.install()


def main() -> int:
    """Run ``chargehand`` with ``sys.argv`` and return its exit code.

    When the command has finished (robot stopped, recording closed, outcome printed), SIGINT and
    SIGTERM are ignored: the interpreter's finalization restores the default handlers, and a
    signal arriving then would otherwise kill the process by signal instead of exiting with the
    code already decided.
    """
    from executive.cli import early
    from executive.cli.interrupts import Interrupted, final_exit_code

    try:
        try:
            early.start(sys.argv[1:])  # the recorder's process imports Rerun while the CLI loads
        except OSError:  # no process to be had now (a limit): the run starts its own, or says why
            pass
        from executive.cli.main import main as run_main  # after the handlers are installed

        code = final_exit_code(run_main())
    except Interrupted as exc:
        print(f"chargehand: {exc}", file=sys.stderr)
        code = 3
    finally:
        early.discard()  # not taken: the arguments were bad, or the command ended before
    INTERRUPTS.finish()
    return final_exit_code(code)


if __name__ == "__main__":
    sys.exit(main())
