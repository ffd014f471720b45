"""Helpers for tests that run the real command line."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]


def chargehand(*args: str, cwd: Path | None = None, timeout: float = 300, env: dict[str, str] | None = None
               ) -> subprocess.CompletedProcess[str]:
    """Run ``chargehand ARGS`` as a user would; returns the completed process."""
    return subprocess.run([str(BIN / "chargehand"), *args], cwd=cwd or REPO, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})


def rrd_verify(path: Path) -> subprocess.CompletedProcess[str]:
    """``rerun rrd verify`` (checks the footer too)."""
    return subprocess.run([str(BIN / "rerun"), "rrd", "verify", str(path)], capture_output=True, text=True,
                          timeout=120)
