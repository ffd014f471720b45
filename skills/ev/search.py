"""The spiral search of the insertion: where to try next when the plug presses flat on the
housing face beside the socket (the port estimate is off by more than the chamfer guides in).

An Archimedean spiral ``r = pitch * theta / (2 pi)`` around the point where the flat contact
was met, in points ``step_m`` apart along the curve, out to ``radius_m``. Offsets in metres in
the port's x-y plane. Pure and deterministic.
"""

from __future__ import annotations

import math


class Spiral:
    """Offsets (x, y) in metres along an Archimedean spiral; ``next()`` is None past ``radius_m``.

    Args:
        pitch_m: distance between turns, m (below the chamfer's capture width, so the opening
            cannot slip between two turns).
        step_m: distance between points along the curve, m.
        radius_m: search radius, m.
    """

    def __init__(self, pitch_m: float, step_m: float, radius_m: float) -> None:
        if not (pitch_m > 0 and step_m > 0 and radius_m > 0):
            raise ValueError(f"spiral: expected pitch, step and radius > 0, got {pitch_m}, {step_m}, {radius_m}")
        self.b = pitch_m / (2 * math.pi)
        self.step_m, self.radius_m = step_m, radius_m
        self.theta = math.sqrt(2 * step_m / self.b)  # arc length ~ b theta^2 / 2 near the centre
        self.points = 0

    def next(self) -> tuple[float, float] | None:
        r = self.b * self.theta
        if r > self.radius_m:
            return None
        out = (r * math.cos(self.theta), r * math.sin(self.theta))
        self.theta += self.step_m / math.hypot(r, self.b)
        self.points += 1
        return out
