"""The recorder's process, started by the console script before anything heavy is imported.

The child imports Rerun and the executive's observers (~0.8 s here); ``chargehand run``
itself imports the CLI, checks the mission and starts the backend meanwhile. Started from
here, ~0.5 s earlier than :mod:`executive.cli.run_cmd` could, the child is ready by the time
the backend has started, so the run does not wait for it. This module imports only the
standard library (through :mod:`executive.spawning`): the spawned child's target is
:func:`_serve`, which imports the recorder there.

Guessing from the raw arguments is safe both ways: a child started for a command that ends
before it records (bad arguments, a mission that does not check) is killed (:func:`discard`;
it was told to open nothing); a run that records without one started here starts its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

_child: tuple[Any, Any] | None = None  # (process, the parent's end of its pipe), not yet taken


def _serve(conn: Any, owner_pid: int) -> None:
    """The child's target (runs in the recorder process; blocks for the run)."""
    from executive.observers.recorder_process import serve

    serve(conn, owner_pid)


def wants_recording(argv: Sequence[str]) -> bool:
    """Whether these arguments of ``chargehand`` look like a recorded ``run``."""
    args = list(argv)
    if not args or args[0] != "run" or "-h" in args or "--help" in args:
        return False
    return "--no-rrd" not in args or "--connect" in args or "--spawn" in args


def start(argv: Sequence[str]) -> None:
    """Spawn the recorder process when ``argv`` is a recorded run. Non-blocking (~10 ms)."""
    global _child
    if _child is not None or not wants_recording(argv):
        return
    from executive.spawning import start_child

    _child = start_child(_serve, "chargehand-recorder")


def take() -> tuple[Any, Any] | None:
    """The process started here and its pipe, once (the run command adopts it), or None."""
    global _child
    child, _child = _child, None
    return child


def discard() -> None:
    """End a child nobody took (the arguments were bad, or the run does not record). It was
    never told to open anything, so it is killed (it may still be importing Rerun). Blocks
    until it has gone (milliseconds)."""
    child = take()
    if child is None:
        return
    proc, conn = child
    proc.kill()
    proc.join(5.0)
    conn.close()
