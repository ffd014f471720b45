"""The learning store: per task, the offset learned over repeated runs, in one YAML file.

Format (``format: chargehand-pih-learning``, ``version: 1``)::

    format: chargehand-pih-learning
    version: 1
    task: peg_in_hole_round            # what was learned (a mission's name by default)
    demonstration_sha256: 3f2a...      # the demonstration the offsets belong to
    sample_dt_s: 0.04                  # offsets are sampled every sample_dt_s of DMP time
    cycles: 3                          # learning cycles stored so far
    offsets:                           # one row per sample: [dx_m, dy_m, dz_m, rx_rad, ry_rad, rz_rad]
    - [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   #   in the hole frame, added to the demonstrated pose
    history:                           # one entry per cycle, oldest first
    - {cycle: 1, execution_time_s: 15.2, demonstration_time_s: 14.4, rms_force_error_n: 1.1, peak_force_n: 3.4}

A file for another demonstration (other ``demonstration_sha256``) is not used: learning starts
over (the caller is told). Reading is bounded (1 MB, 20 000 samples) and every field is checked
with file:line errors. Writes go to a temporary file renamed over the old one, under an
exclusive lock (``<file>.lock``, waited for at most 10 s), so parallel runs never corrupt it.
"""

from __future__ import annotations

import fcntl
import math
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from perception.errors import FileFormatError
from perception.yamlio import YamlDocument, dump_yaml
from skills.pih.control import OffsetTable

FORMAT = "chargehand-pih-learning"
VERSION = 1
MAX_BYTES = 1_000_000
MAX_SAMPLES = 20_000
MAX_HISTORY = 1000
LOCK_TIMEOUT_S = 10.0


class LearningFileError(ValueError):
    """A learning file is malformed or cannot be written; the message names the file (and line)."""


@dataclass
class LearningState:
    """What a task has learned. ``offsets`` is None before the first cycle."""

    task: str
    demonstration_sha256: str
    offsets: OffsetTable | None = None
    cycles: int = 0
    history: list[dict[str, Any]] = field(default_factory=list)


def load_learning(path: str | Path, task: str, demonstration_sha256: str) -> tuple[LearningState, str]:
    """The learned state for ``task`` from ``path`` and a note for the log: a fresh state when the
    file does not exist or belongs to another demonstration. Raises LearningFileError when the
    file exists but is malformed."""
    p = Path(path)
    fresh = LearningState(task, demonstration_sha256)
    if not p.exists():
        return fresh, f"no learning file at {p}: first cycle"
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise LearningFileError(f"{p}: cannot read the learning file: {exc.strerror}") from None
    if size > MAX_BYTES:
        raise LearningFileError(f"{p}: {size} bytes, more than the {MAX_BYTES} a learning file may have")
    try:
        doc = YamlDocument(p)
        doc.check_keys(["format", "version", "task", "demonstration_sha256", "sample_dt_s", "cycles", "offsets"],
                       ["history"])
        if doc.value("format") != FORMAT:
            raise doc.error("format", f"expected {FORMAT!r}, got {doc.value('format')!r}")
        if doc.value("version") != VERSION:
            raise doc.error("version", f"expected {VERSION}, got {doc.value('version')!r}")
        for key in ("task", "demonstration_sha256"):
            if not isinstance(doc.value(key), str):
                raise doc.error(key, f"expected text, got {doc.value(key)!r}")
        dt = doc.number("sample_dt_s")
        assert dt is not None
        if not 0.001 <= dt <= 1.0:
            raise doc.error("sample_dt_s", f"expected 0.001 to 1 s, got {dt}")
        cycles = doc.value("cycles")
        if not isinstance(cycles, int) or isinstance(cycles, bool) or cycles < 0:
            raise doc.error("cycles", f"expected a whole number >= 0, got {cycles!r}")
        rows = doc.value("offsets")
        if not isinstance(rows, list) or not 1 <= len(rows) <= MAX_SAMPLES:
            raise doc.error("offsets", f"expected 1 to {MAX_SAMPLES} rows of 6 numbers")
        offsets = doc.array("offsets")
        if offsets.ndim != 2 or offsets.shape[1] != 6:
            raise doc.error("offsets", f"expected rows of 6 numbers (m, rad), got shape {offsets.shape}")
        if np.abs(offsets[:, :3]).max() > 0.05 or np.abs(offsets[:, 3:]).max() > 0.5:
            raise doc.error("offsets", "expected offsets within 50 mm and 0.5 rad")
        history = doc.value("history") or []
        if not isinstance(history, list) or len(history) > MAX_HISTORY or not all(isinstance(h, dict) for h in history):
            raise doc.error("history", f"expected a list of at most {MAX_HISTORY} mappings")
    except FileFormatError as exc:
        raise LearningFileError(str(exc)) from None
    if doc.value("task") != task or doc.value("demonstration_sha256") != demonstration_sha256:
        return fresh, (f"{p} holds what was learned for task {doc.value('task')!r} with another demonstration: "
                       "learning starts over")
    state = LearningState(task, demonstration_sha256, OffsetTable(dt, offsets), cycles, list(history))
    return state, f"{p}: {cycles} learning cycle(s) so far"


@contextmanager
def _locked(path: Path, timeout_s: float = LOCK_TIMEOUT_S) -> Iterator[None]:
    lock = path.with_name(path.name + ".lock")
    fd = os.open(lock, os.O_CREAT | os.O_RDWR, 0o644)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise LearningFileError(f"{path}: another run holds {lock} for more than {timeout_s:g} s") \
                        from None
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)


def save_learning(path: str | Path, state: LearningState) -> None:
    """Write ``state`` (atomically, under the file's lock). Raises LearningFileError."""
    p = Path(path)
    if state.offsets is None:
        raise LearningFileError(f"{p}: nothing learned yet to save")
    data = {"format": FORMAT, "version": VERSION, "task": state.task,
            "demonstration_sha256": state.demonstration_sha256, "sample_dt_s": float(state.offsets.dt_s),
            "cycles": int(state.cycles),
            "offsets": [[float(f"{v:.9g}") for v in row] for row in state.offsets.values],
            "history": [{k: (round(v, 4) if isinstance(v, float) and math.isfinite(v) else v) for k, v in h.items()}
                        for h in state.history[-MAX_HISTORY:]]}
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        with _locked(p):
            tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
            dump_yaml(tmp, data, header="chargehand peg-in-hole learning store (docs/peg_in_hole.md)")
            tmp.replace(p)
    except OSError as exc:
        raise LearningFileError(f"{p}: cannot write the learning file: {exc}") from None
