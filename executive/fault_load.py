"""A mission checked together with the faults asked for on the command line (``--faults``):
the faults' overrides applied, every fault checked against the mission, before any run."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from executive.faults import ResolvedFault, check_faults, load_faults, parse_faults, resolve_faults
from executive.load import CheckedMission, load_mission
from executive.registry import Registry, load_backends, load_skills


def load_with_faults(path: str, overrides: Sequence[str | tuple[str, str]], fault_texts: Sequence[str],
                     skills: Registry[Any] | None = None, backends: Registry[Any] | None = None
                     ) -> tuple[CheckedMission, list[ResolvedFault]]:
    """The checked mission with the faults' overrides applied, and the checked faults. Raises
    MissionError or ChargehandError (exit 2) naming the file, the ``--set`` or the fault."""
    skills = skills if skills is not None else load_skills()
    backends = backends if backends is not None else load_backends()
    mission = load_mission(path, skills, backends, overrides)
    specs = parse_faults(fault_texts)
    if not specs:
        return mission, []
    faults = resolve_faults(specs, load_faults(), mission.spec.robot.backend)
    extra = [o for f in faults for o in f.overrides()]
    if extra:
        mission = load_mission(path, skills, backends, [*overrides, *extra])
    check_faults(faults, mission)
    return mission, faults
