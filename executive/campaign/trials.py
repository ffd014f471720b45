"""What a campaign runs: seeds, ``--randomize key=LOW:HIGH`` ranges and faults, as trials.

A trial is one run: a seed, at most one fault (``--faults a,b`` runs every seed once per fault)
and a value drawn for every randomized key. The draw depends only on the seed and the key, so a
trial is the same wherever and whenever it runs (another worker, a resumed campaign).
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field

from executive.errors import ChargehandError

MAX_SEEDS = 100_000
"""Most seeds one campaign runs."""
MAX_SEED = 2**32 - 1
"""Largest seed (the simulation's generators take 32-bit seeds)."""
MAX_RANGES = 32
"""Most ``--randomize`` keys."""


def parse_seeds(text: str) -> list[int]:
    """``"0:20"`` (start:stop, stop excluded), ``"3,5,8"`` or ``"7"``; each seed in
    [0, 2^32), at most :data:`MAX_SEEDS` of them. Raises ChargehandError otherwise."""
    expected = f"START:STOP or a comma list of integers from 0 to {MAX_SEED}"
    if len(text) > 20 * MAX_SEEDS:
        raise ChargehandError(f"--seeds: expected at most {MAX_SEEDS} seeds, found a {len(text)}-character list")
    try:
        if ":" in text:
            start, stop = (int(v) for v in text.split(":", 1))
            if not 0 <= start <= stop <= MAX_SEED + 1:
                raise ValueError
            if stop - start > MAX_SEEDS:
                raise ChargehandError(f"--seeds: expected at most {MAX_SEEDS} seeds, found {stop - start} in '{text}'")
            seeds = list(range(start, stop))
        else:
            seeds = [int(v) for v in text.split(",") if v.strip()]
            if any(not 0 <= s <= MAX_SEED for s in seeds):
                raise ValueError
    except ValueError:
        raise ChargehandError(f"--seeds: expected {expected}, found '{text[:60]}'") from None
    if not seeds:
        raise ChargehandError(f"--seeds: '{text}' selects no seed")
    if len(seeds) > MAX_SEEDS:
        raise ChargehandError(f"--seeds: expected at most {MAX_SEEDS} seeds, found {len(seeds)}")
    return seeds


@dataclass(frozen=True)
class RandomRange:
    """``--randomize key=LOW:HIGH``: a uniform draw in [low, high] for the ``--set`` key ``key``
    (an integer draw when both ends are written as integers)."""

    key: str
    low: float
    high: float
    integer: bool = False

    def draw(self, seed: int) -> float | int:
        """The value of trial ``seed`` (deterministic: string seeding hashes with SHA-512)."""
        rng = random.Random(f"chargehand-randomize:{seed}:{self.key}")
        if self.integer:
            return rng.randint(int(self.low), int(self.high))
        return round(rng.uniform(self.low, self.high), 9)


def parse_randomize(texts: Sequence[str]) -> list[RandomRange]:
    """Parse ``key.path=LOW:HIGH`` items. Raises ChargehandError naming the item."""
    out: list[RandomRange] = []
    for text in texts:
        where = f"--randomize {text}"
        key, eq, rng = text.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ChargehandError(f"{where}: expected key.path=LOW:HIGH, found no '='")
        low_s, colon, high_s = rng.partition(":")
        try:
            if not colon:
                raise ValueError
            low, high = float(low_s), float(high_s)
        except ValueError:
            raise ChargehandError(f"{where}: expected LOW:HIGH numbers after '=', found '{rng}'") from None
        if not (math.isfinite(low) and math.isfinite(high)) or low >= high:
            raise ChargehandError(f"{where}: expected finite LOW < HIGH, found {low:g} and {high:g}")
        if any(r.key == key for r in out):
            raise ChargehandError(f"{where}: '{key}' is randomized twice")
        integer = _is_int(low_s) and _is_int(high_s)
        out.append(RandomRange(key, low, high, integer))
    if len(out) > MAX_RANGES:
        raise ChargehandError(f"--randomize: expected at most {MAX_RANGES} keys, found {len(out)}")
    return out


def _is_int(text: str) -> bool:
    try:
        int(text.strip())
    except ValueError:
        return False
    return True


@dataclass(frozen=True)
class Trial:
    """One run of a campaign: ``seed``, the fault's label (``""``: none) and the drawn values."""

    seed: int
    fault: str = ""
    values: tuple[tuple[str, float | int], ...] = field(default=())

    @property
    def key(self) -> tuple[int, str]:
        """What identifies the trial in a results folder (seed and fault)."""
        return (self.seed, self.fault)

    @property
    def name(self) -> str:
        """A file-name stem: ``seed0003`` or ``seed0003-camera_blackout``."""
        safe = "".join(c if c.isalnum() or c in "_-" else "_" for c in self.fault.split(":", 1)[0])
        return f"seed{self.seed:04d}" + (f"-{safe}" if safe else "")

    def overrides(self) -> list[tuple[str, str]]:
        """The drawn values as ``--set`` overrides, labelled ``--randomize``."""
        return [(f"--randomize {k} (seed {self.seed})", f"{k}={v}") for k, v in self.values]


def plan(seeds: Sequence[int], faults: Sequence[str], ranges: Sequence[RandomRange]) -> list[Trial]:
    """Every trial: each seed once per fault label (once with none when ``faults`` is empty)."""
    labels = list(faults) or [""]
    return [Trial(s, f, tuple((r.key, r.draw(s)) for r in ranges)) for f in labels for s in seeds]
