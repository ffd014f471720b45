"""Load-time check that every force guard holds at the mission's control rate.

A guard is only as good as the distance the tool travels before it stops: one guard period at
the motion's speed (the backend's guard rate for a hardware guard, the control period for a
guard the skill checks in ``tick``), plus the braking distance at the mission's
``max_tcp_accel_mps2``, capped by how far the motion can go at all. Against the backend's
contact stiffness that travel adds ``stiffness * travel`` to the threshold. The result must
fit under ``limits.max_force_n``, or the mission is refused with the numbers and the speed or
rate that would fit.
"""

from __future__ import annotations

import math

from executive.backend import ContactModel
from executive.errors import Diagnostic
from executive.mission import MissionSpec
from executive.skill import GuardedMotion
from executive.tree import SequenceNode
from executive.yamlsrc import Locator


def overshoot_n(g: GuardedMotion, contact: ContactModel, period_s: float, decel_mps2: float) -> tuple[float, float]:
    """(force above the threshold when the motion has stopped, N; travel past the threshold, m)."""
    travel = g.speed_mps * period_s + g.speed_mps ** 2 / (2 * decel_mps2)
    if g.travel_m is not None:
        travel = min(travel, g.travel_m)
    return contact.stiffness_npm * travel, travel


def safe_speed_mps(margin_n: float, contact: ContactModel, period_s: float, decel_mps2: float) -> float:
    """The fastest speed whose overshoot stays within ``margin_n``: v^2/(2a) + T v = margin/k."""
    if margin_n <= 0:
        return 0.0
    a, t = decel_mps2, period_s
    return a * (-t + math.sqrt(t * t + 2 * margin_n / (contact.stiffness_npm * a)))


def check_guards(root: SequenceNode, spec: MissionSpec, locator: Locator, contact: ContactModel | None,
                 rate_hz: float) -> list[Diagnostic]:
    """Every guarded motion of every skill state, checked at ``rate_hz`` (see module doc)."""
    if contact is None:
        return []
    limit = spec.limits.max_force_n
    decel = spec.limits.max_tcp_accel_mps2
    diags = []
    for leaf in root.leaves():
        if leaf.skill_cls is None or leaf.params is None:
            continue
        for g in leaf.skill_cls.guarded_motions(leaf.params):
            hardware = g.checked_by == "hardware"
            period = contact.guard_period_s if hardware else 1.0 / rate_hz
            extra, travel = overshoot_n(g, contact, period, decel)
            peak = g.threshold_n + extra
            if peak <= limit:
                continue
            fit = safe_speed_mps(limit - g.threshold_n, contact, period, decel)
            how = (f"the robot checks its guard every {period * 1000:g} ms" if hardware else
                   f"the skill reads the force once per control period ({period * 1000:g} ms at {rate_hz:g} Hz)")
            hint = f"use at most {fit:.4f} m/s" if fit > 0 else "lower the threshold"
            if not hardware:
                stop_m = g.speed_mps ** 2 / (2 * decel)
                room = (limit - g.threshold_n) / contact.stiffness_npm - stop_m
                if room > 0 and g.speed_mps > 0:
                    hint += f", or a control rate of at least {math.ceil(g.speed_mps / room):g} Hz"
            diags.append(locator.diag(
                leaf.key_path + ("params", *g.speed_param.split(".")),
                f"state {leaf.label} (skill '{leaf.spec.skill}'): params.{g.speed_param}: a guarded motion at "
                f"{g.speed_mps:g} m/s stopping at {g.threshold_n:g} N travels {travel * 1000:.2f} mm before it stops "
                f"({how}; braking at {decel:g} m/s^2); against the contact stiffness of "
                f"{contact.stiffness_npm:g} N/m that is {peak:.0f} N, above limits.max_force_n = {limit:g} N; {hint}"))
    return diags
