"""Built-in faults (entry-point group ``chargehand.faults``, protocol in :mod:`executive.faults`).

Cell faults arm a switch of :mod:`hardware.sim.faults` on the ``sim`` backend's charging cell
(times on the simulated clock, s, from the start of the run). Skill faults wrap one state's skill
class on any backend. Defaults are chosen for ``missions/ev_charging.yaml`` (touch from ~3.4 s,
slide ~4.8-11.7 s, insertion ~11.7-18.4 s) so that each fault hits the phase it is about; every
one of them must end the mission safe (exit 1 or 4, the plug out of the socket, the force under
the limit), which ``tests/faults/`` checks.

    chargehand run missions/ev_charging.yaml --faults ft_spike:start_s=15,force_n=130
    chargehand run missions/ev_charging.yaml --faults skill_raises:state=open_cover.touch
    chargehand campaign missions/ev_charging.yaml --seeds 0:5 --faults camera_blackout,cover_jammed
"""

from __future__ import annotations

import os
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from executive.errors import ChargehandError
from executive.faults import FaultRun
from executive.skill import RUNNING, SkillContext, Status
from executive.tree import SkillNode

FOREVER_S = 1e6
"""A window that lasts the whole run, s."""


class _Params(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class WindowParams(_Params):
    start_s: float = Field(0.0, ge=0, le=FOREVER_S, description="when it starts, s of run time")
    duration_s: float = Field(FOREVER_S, gt=0, le=FOREVER_S, description="how long it lasts, s")


class _CellFault:
    """A fault switch of the simulated cell (``hardware.sim.faults``)."""

    name = ""
    description = ""
    backends: tuple[str, ...] = ("sim",)
    params_model: type[BaseModel] = WindowParams
    kind = ""

    def overrides(self, params: Any) -> list[str]:
        return []

    def check(self, mission: Any, params: Any) -> str | None:
        return None

    def values(self, params: Any) -> dict[str, Any]:
        """The switch's values beyond its window: every param but ``start_s`` and ``duration_s``."""
        return {k: v for k, v in params.model_dump().items() if k not in WindowParams.model_fields}

    def apply(self, run: FaultRun, params: Any) -> None:
        cell = getattr(run.backend, "cell", None)
        faults = getattr(cell, "faults", None)
        if faults is None:
            raise ChargehandError(f"--faults {self.name}: the backend has no fault switches "
                                  f"(the sim backend's charging cell has them)")
        faults.add(self.kind or self.name, params.start_s, params.duration_s, **self.values(params))


class CameraBlackout(_CellFault):
    name = "camera_blackout"
    description = "every camera frame is black; locate_port must end 'not_found'"


class TagOccluded(_CellFault):
    name = "tag_occluded"
    description = "a grey card hangs in front of the tag (visual only); locate_port must end 'not_found'"


class FtDropoutParams(WindowParams):
    start_s: float = Field(4.0, ge=0, le=FOREVER_S, description="when the sensor stops answering, s")


class FtDropout(_CellFault):
    name = "ft_dropout"
    description = "the F/T sensor stops answering (default while touching the cover): a hardware fault, exit 4"
    params_model = FtDropoutParams


class FtStuckParams(WindowParams):
    start_s: float = Field(3.5, ge=0, le=FOREVER_S, description="when the reading freezes, s")


class FtStuck(_CellFault):
    name = "ft_stuck"
    description = ("the F/T reading freezes (default before the cover is touched): touch_cover fails naming the "
                   "frozen sensor before its overshoot")
    params_model = FtStuckParams


class FtSpikeParams(WindowParams):
    start_s: float = Field(15.0, ge=0, le=FOREVER_S, description="when, s (default: during the insertion)")
    duration_s: float = Field(0.05, gt=0, le=FOREVER_S, description="how long, s")
    force_n: float = Field(120.0, ge=-1000, le=1000, description="force added to the reading along TCP z, N")


class FtSpike(_CellFault):
    name = "ft_spike"
    description = "a force spike in the reading (default 120 N during the insertion): the watchdog trips"
    params_model = FtSpikeParams



class CoverJammedParams(WindowParams):
    torque_nm: float = Field(20.0, gt=0, le=1000, description="torque the jammed hinge resists, N m")


class CoverJammed(_CellFault):
    name = "cover_jammed"
    description = "the cover hinge is held shut: l_slide ends 'cover_stuck' (twice), then the plug retracts"
    params_model = CoverJammedParams



class CoverFlopsParams(WindowParams):
    start_s: float = Field(11.8, ge=0, le=FOREVER_S, description="when the stop breaks, s (default: just "
                           "after the cover was opened)")
    torque_nm: float = Field(0.3, gt=0, le=100, description="the spring pulling the cover shut, N m")


class CoverFlops(_CellFault):
    name = "cover_flops"
    description = "the cover's open stop breaks and it swings shut in front of the socket: the insertion fails"
    params_model = CoverFlopsParams



class PortMovedParams(WindowParams):
    offset_m: tuple[float, float, float] = Field((0.0, 0.2, 0.0), description="move in base, m (default 0.2 m "
                                                 "sideways: far beyond the +-10 mm the mission searches)")


class PortMoved(_CellFault):
    name = "port_moved"
    description = "the port is moved (default 0.2 m sideways at the start): the tag is out of view, 'not_found'"
    params_model = PortMovedParams



class PlugSlippedParams(WindowParams):
    start_s: float = Field(12.0, ge=0, le=FOREVER_S, description="when, s (default: as the plug aligns)")
    offset_m: tuple[float, float] = Field((0.006, 0.0), description="slip in TCP x-y, m (6 mm: 4 times the "
                                          "chamfer's capture; the insertion's spiral search finds the socket)")
    ramp_s: float = Field(0.5, gt=0, le=60, description="time the slip takes, s")


class PlugSlipped(_CellFault):
    name = "plug_slipped"
    description = ("the plug slips in the gripper (default 6 mm sideways while aligning): the insertion lands flat "
                   "on the face and must search for the socket")
    params_model = PlugSlippedParams



# ---------------------------------------------------------------------- perception faults
class WrongTemplateParams(_Params):
    texture_seed: int = Field(7, ge=0, le=2**32 - 1, description="seed of the wrong tag texture (the cell's tag "
                              "is 2021 by default; any other seed is another pattern)")


class WrongTemplate:
    """Every ``locate_port`` state is given a template that is not the tag on the cover: another
    texture of :func:`hardware.sim.tag_template_image` (same size, same style, another pattern),
    written to a temporary file when the fault is armed."""

    name = "wrong_template"
    description = ("the tag detector gets a template that is not the tag on the cover: locate_port must end "
                   "'not_found' naming the template mismatch")
    backends: tuple[str, ...] = ()
    params_model: type[BaseModel] = WrongTemplateParams

    def overrides(self, params: Any) -> list[str]:
        return []

    def check(self, mission: Any, params: Any) -> str | None:
        if not self._nodes(mission):
            return "the mission has no locate_port state"
        return None

    @staticmethod
    def _nodes(mission: Any) -> list[SkillNode]:
        return [n for n in mission.root.walk() if isinstance(n, SkillNode) and n.spec.skill == "locate_port"]

    def template(self, params: Any) -> str:
        """The wrong template's PNG (written once per texture seed), its path."""
        import tempfile
        from pathlib import Path

        from hardware.sim.textures import tag_template_image, write_png

        path = Path(tempfile.gettempdir()) / f"chargehand-wrong-template-{params.texture_seed}.png"
        if not path.exists():
            tmp = path.with_suffix(f".{os.getpid()}.png")
            write_png(tmp, tag_template_image(seed=params.texture_seed))
            tmp.replace(path)  # atomic: parallel trials never read half a file
        return str(path)

    def apply(self, run: FaultRun, params: Any) -> None:
        template = self.template(params)
        for node in self._nodes(run.mission):
            locate: Any = node.params  # a checked mission's LocateParams
            node.params = locate.model_copy(update={"tag": locate.tag.model_copy(update={"template": template})})


# ---------------------------------------------------------------------- skill faults
class SkillFaultParams(_Params):
    state: str = Field(description="the state whose skill misbehaves, as in --set (open_cover.touch)")
    after_s: float = Field(0.0, ge=0, le=FOREVER_S, description="run time in the state before it does, s")


class SkillHangsParams(SkillFaultParams):
    timeout_s: float = Field(2.0, gt=0, le=86400, description="timeout_s given to the state, s")


def _node(mission: Any, fault: str, state: str) -> SkillNode:
    want = state.replace(".", "/")
    for node in mission.root.walk():
        if isinstance(node, SkillNode) and node.path_str == want:
            return node
    names = ", ".join(n.path_str.replace("/", ".") for n in mission.root.walk() if isinstance(n, SkillNode))
    raise ChargehandError(f"--faults {fault}: state: expected a skill state ({names}), found '{state}'")


class _SkillFault:
    name = ""
    description = ""
    backends: tuple[str, ...] = ()
    params_model: type[BaseModel] = SkillFaultParams

    def overrides(self, params: Any) -> list[str]:
        return []

    def check(self, mission: Any, params: Any) -> str | None:
        """Why the fault cannot apply to ``mission`` (no such skill state), else None."""
        try:
            _node(mission, self.name, params.state)
        except ChargehandError as exc:
            return str(exc)
        return None

    def misbehave(self, skill: Any, ctx: SkillContext) -> Status:
        raise NotImplementedError

    def apply(self, run: FaultRun, params: Any) -> None:
        node = _node(run.mission, self.name, params.state)
        base = node.skill_cls
        assert base is not None  # a checked mission has every skill class
        fault, after_s = self, params.after_s

        def start(skill: Any, ctx: SkillContext) -> None:
            skill._fault_t0_s = ctx.now_s()
            base.start(skill, ctx)

        def tick(skill: Any, ctx: SkillContext) -> Status:
            if ctx.now_s() - skill._fault_t0_s >= after_s:
                return fault.misbehave(skill, ctx)
            return base.tick(skill, ctx)

        node.skill_cls = type(f"Faulty{base.__name__}", (base,), {"start": start, "tick": tick,
                                                                   "__doc__": base.__doc__})


class InjectedFault(RuntimeError):
    """The exception ``skill_raises`` raises."""


class SkillRaises(_SkillFault):
    name = "skill_raises"
    description = "the state's skill raises in tick() after after_s: the state fails, the mission recovers"

    def misbehave(self, skill: Any, ctx: SkillContext) -> Status:
        raise InjectedFault(f"injected fault skill_raises in '{ctx.state_path}'")


class SkillHangs(_SkillFault):
    name = "skill_hangs"
    description = ("the state's skill never finishes after after_s (the state gets timeout_s): the timeout "
                   "fires, the skill is stopped, the mission recovers")
    params_model = SkillHangsParams

    def overrides(self, params: Any) -> list[str]:
        return [f"{params.state}.timeout_s={params.timeout_s}"]

    def misbehave(self, skill: Any, ctx: SkillContext) -> Status:
        return RUNNING
