"""A recording file's life on disk: claimed by one run, checked whole when it closes.

Two runs writing the same ``--rrd`` path would interleave their bytes into a file neither
viewer nor ``inspect`` can read. A run therefore claims its path first, with a lock file beside
it (``NAME.rrd.lock``, created exclusively, holding the writer's pid): a second run is told
which process writes there and stops before anything moves. A lock left by a process that no
longer exists (killed) is taken over.

When the recording closes, the file must end with its footer: a write that failed (a full
disk, a file-size limit) leaves it without one, and the run reports the recording as not
complete instead of printing the path of an unreadable file.
"""

from __future__ import annotations

import os
import sys
import threading
import warnings
from pathlib import Path
from typing import Any

from executive.errors import ChargehandError


class RrdClaim:
    """The exclusive right of this process to write ``path`` (a ``.rrd``); :meth:`release`
    when the file is closed. Raises ChargehandError when another live process holds it."""

    def __init__(self, path: Path, owner_pid: int | None = None) -> None:
        """``owner_pid``: the run's process named in the lock (default this one; the recorder
        process claims the file for the run that started it)."""
        self.path = path
        pid = owner_pid or os.getpid()
        self.lock = path.with_name(path.name + ".lock")
        self._held = False
        for _ in range(2):
            try:
                fd = os.open(self.lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                owner = _owner(self.lock)
                if owner is not None and _alive(owner):
                    raise ChargehandError(f"--rrd {path}: another run (pid {owner}) is writing this recording; "
                                          "choose another path or wait for it to end") from None
                self.lock.unlink(missing_ok=True)  # left by a process that is gone
                continue
            except OSError as exc:
                raise ChargehandError(f"--rrd {path}: cannot write beside it ({exc.strerror})") from None
            with os.fdopen(fd, "w") as f:
                f.write(f"{pid}\n")
            self._held = True
            return
        raise ChargehandError(f"--rrd {path}: could not claim {self.lock}")

    def release(self) -> None:
        """Remove the lock file (idempotent)."""
        if self._held:
            self._held = False
            self.lock.unlink(missing_ok=True)


def _owner(lock: Path) -> int | None:
    try:
        return int(lock.read_text(encoding="ascii", errors="replace").strip() or "0") or None
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def incomplete(path: Path) -> str | None:
    """Why the closed recording at ``path`` is not whole (missing, empty, no footer), or None.
    Reads only the footer (milliseconds). Blocks."""
    import rerun as rr

    if not path.exists() or path.stat().st_size == 0:
        return f"{path} was not written"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rr.chunk.RrdReader(str(path))
        except Exception as exc:
            return f"{path} cannot be read: {exc}"
    if any("no footer" in str(w.message) for w in caught):
        return f"{path} has no footer: a write failed (disk full?); what was written can still be inspected"
    return None


SINK_START_TIMEOUT_S = 15.0
"""Longest wait for the recording's sinks to start (s)."""


def start_sinks(rec: Any, sinks: list[Any], blueprint: Any, claim: RrdClaim | None,
                timeout_s: float = SINK_START_TIMEOUT_S) -> None:
    """``rec.set_sinks(*sinks)`` with a deadline. Rerun 0.41 blocks for good in ``set_sinks`` when
    the file sink cannot write its first bytes (a full disk, a file-size limit). This is called
    before the backend exists, so nothing can have moved: on the deadline the process says why
    and exits with code 2 at once (the stuck SDK thread would also block a normal exit)."""
    done = threading.Event()

    def run() -> None:
        rec.set_sinks(*sinks, default_blueprint=blueprint)
        done.set()

    threading.Thread(target=run, name="rrd-sinks", daemon=True).start()
    if done.wait(timeout_s):
        return
    if claim is not None:
        claim.release()
    where = f" {claim.path}" if claim is not None else ""
    sys.stderr.write(f"chargehand: the recording{where} could not be started within {timeout_s:g} s "
                     "(is the disk full?); nothing moved\n")
    sys.stderr.flush()
    sys.stdout.flush()
    os._exit(2)
