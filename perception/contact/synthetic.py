"""Synthetic contact data in the spirit of the paper's Fig. 10 (until the simulated cell records
real insertions): free insertions keep |Fx|, |Fy| within ~10 N and |Mx|, |My| within ~2 N m;
jammed or misaligned contacts push sideways harder, with moments following the forces through
the compliant mount's lever arm."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def synthetic_contact_samples(count: int, seed: int = 0, jammed_fraction: float = 0.5, lever_m: float = 0.08
                              ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """``count`` wrenches (N, 6) ``[Fx, Fy, Fz, Mx, My, Mz]`` and labels (1 advance, 0 jammed)."""
    rng = np.random.default_rng(seed)
    jammed = rng.random(count) < jammed_fraction
    direction = rng.uniform(0.0, 2.0 * np.pi, count)
    lateral = np.where(jammed, rng.uniform(6.0, 25.0, count), np.abs(rng.normal(0.0, 3.5, count)))
    fx, fy = lateral * np.cos(direction), lateral * np.sin(direction)
    fz = np.where(jammed, rng.uniform(-40.0, -10.0, count), rng.uniform(-15.0, -3.0, count))
    # moment from the lateral force on the mount's lever plus contact-point scatter
    mx = -fy * lever_m + rng.normal(0.0, np.where(jammed, 0.5, 0.25), count)
    my = fx * lever_m + rng.normal(0.0, np.where(jammed, 0.5, 0.25), count)
    mz = rng.normal(0.0, 0.05, count)
    wrenches = np.column_stack([fx, fy, fz, mx, my, mz])
    return wrenches, (~jammed).astype(np.int64)
