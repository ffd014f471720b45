"""Runs ``chargehand`` command lines in one process under a memory cap, for the hostile-file tests.

Usage: ``python hostile_worker.py HEADROOM_MB < cases``. The worker imports the CLI, runs the
warm-up command lines given as the first input line (a JSON list of argv lists: they load the
detectors, scikit-learn and OpenCV's thread pool), then caps its address space
(``RLIMIT_AS``) at its current size plus HEADROOM_MB and prints ``ready``. After that each input
line is one argv (JSON); each output line is one JSON object: ``code`` (the exit code that
``chargehand`` would return; None when an exception escaped), ``stderr``, ``seconds`` (from
the call to the message, as a user waits for it) and ``error`` (the traceback of an escaped
exception, else None). Running every case in one process keeps each to milliseconds instead of
the CLI's start-up of seconds; the cap makes a loader that allocates what a file claims fail.
"""

from __future__ import annotations

import contextlib
import io
import json
import resource
import sys
import time
import traceback


def vm_size_bytes() -> int:
    """The process's current virtual memory size (Linux ``/proc/self/status``)."""
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmSize in /proc/self/status")


def run(chargehand, argv: list[str]) -> dict:
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    code, error = None, None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = chargehand(argv)
    except SystemExit as exit_:  # argparse: a usage error in the test itself
        code, error = exit_.code, f"SystemExit({exit_.code}): {err.getvalue()}"
    except BaseException:  # MemoryError, RecursionError, anything: the test reports it
        error = traceback.format_exc()
    return {"code": code, "stderr": err.getvalue(), "seconds": time.perf_counter() - start, "error": error}


def main() -> int:
    headroom = int(sys.argv[1]) << 20
    from executive.cli.main import main as chargehand

    for argv in json.loads(sys.stdin.readline()):
        run(chargehand, argv)
    cap = vm_size_bytes() + headroom
    resource.setrlimit(resource.RLIMIT_AS, (cap, resource.getrlimit(resource.RLIMIT_AS)[1]))
    print("ready", flush=True)
    for line in sys.stdin:
        print(json.dumps(run(chargehand, json.loads(line))), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
