"""The insertion's spiral search: points along an Archimedean spiral, evenly spaced, with turns
``pitch`` apart (so the opening cannot slip between them), and an end at the radius."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skills.ev.search import Spiral


def test_points_are_evenly_spaced_turns_pitch_apart_and_end_at_the_radius():
    sp = Spiral(pitch_m=0.001, step_m=0.0007, radius_m=0.004)
    pts = []
    while (p := sp.next()) is not None:
        pts.append(p)
    xy = np.array(pts)
    r = np.hypot(xy[:, 0], xy[:, 1])
    gaps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    assert r.max() <= 0.004 and r.max() > 0.0037 and np.all(np.diff(r) > 0)
    assert gaps.min() > 0.0005 and gaps.max() < 0.0009
    # every point of the disc is within half a pitch (plus half a step) of the spiral
    grid = np.array([(x, y) for x in np.linspace(-0.0035, 0.0035, 15) for y in np.linspace(-0.0035, 0.0035, 15)
                     if math.hypot(x, y) < 0.0035])
    nearest = np.min(np.linalg.norm(grid[:, None, :] - xy[None, :, :], axis=2), axis=1)
    assert nearest.max() < 0.5 * 0.001 + 0.5 * 0.0007
    assert len(pts) == sp.points and 50 < len(pts) < 120


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="spiral"):
        Spiral(0.0, 0.001, 0.004)
