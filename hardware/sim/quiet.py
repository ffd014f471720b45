"""Import PyBullet without the build banner it writes to standard error on import (every
``chargehand`` command would start with it)."""

from __future__ import annotations

import ctypes
import os
import sys


def import_pybullet_quietly() -> None:
    """Import ``pybullet`` once with file descriptor 2 pointed at /dev/null. Idempotent."""
    if "pybullet" in sys.modules:
        return
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr (e.g. captured): import as is
        import pybullet
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        import pybullet  # noqa: F401

        ctypes.CDLL(None).fflush(None)  # the banner sits in C's stdio buffer: flush it to /dev/null
    finally:
        os.dup2(saved, fd)
        os.close(devnull)
        os.close(saved)
