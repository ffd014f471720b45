"""Insertion: align in front of the socket, then the paper's SVM-gated step-and-correct loop.

Positions are in the estimated port frame (blackboard ``port2base``), TCP axes = port axes:
the wrench's Fx, Fy (tool frame) are then the port's x, y components.
"""

from __future__ import annotations

from enum import Enum
from functools import lru_cache
from importlib import resources
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import AfterValidator, BaseModel

from executive import telemetry as tm
from executive.params import AccelMps2, ForceN, MissionFile, SpeedMps, param
from executive.skill import FAILED, RUNNING, Done, GuardedMotion, Skill, SkillContext, SkillParams, Status
from hardware.interface import MotionStatus
from perception.contact import ADVANCE, wrench_features
from perception.errors import PerceptionError
from skills.common import force_norm, motion_done, stop_if_moving
from skills.ev.common import in_port, tcp_in_port
from skills.ev.cover import _nominal_port
from skills.ev.search import Spiral
from skills.motion import MotionSkill

if TYPE_CHECKING:
    from perception.contact.classifier import ContactClassifier

DEFAULT_MODEL = "contact_svm.skops"


def default_model_path() -> str:
    """The contact model shipped with chargehand (trained on the simulated cell)."""
    return str(resources.files("skills") / "data" / DEFAULT_MODEL)


@lru_cache(maxsize=4)
def contact_model(path: str) -> ContactClassifier:
    """The contact model in ``path`` (loaded once; skops, trusted types only). ValueError if not."""
    from perception.contact.model_io import load_contact_model  # scikit-learn and skops: on first use

    try:
        return load_contact_model(path)
    except PerceptionError as exc:
        raise ValueError(f"expected a contact model that can work (.skops from chargehand train-contact), "
                         f"refused {exc}") from None


def _model_ok(path: str | None) -> str | None:
    if path is not None:
        contact_model(path)
    return path


ModelFile = Annotated[MissionFile, AfterValidator(_model_ok)]


class AlignParams(SkillParams):
    pre_insert_m: float = param(0.03, unit="m", gt=0, le=0.3, doc="stop this far in front of the socket opening")
    offset_m: tuple[float, float] = param((0.0, 0.0), unit="m",
                                          doc="deliberate lateral error (port x, y), for tests and experiments")
    speed_mps: SpeedMps = param(0.05, doc="TCP speed")
    accel_mps2: AccelMps2 = param(0.5, doc="TCP acceleration")


class Align(MotionSkill):
    """Move to the pre-insertion pose on the socket axis, computed from the port estimate."""

    name = "align"
    Params = AlignParams
    params: AlignParams
    reads = ("port2base",)

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        return {"pre_insert_m": 0.2}, {"port2base": _nominal_port()}

    def start(self, ctx: SkillContext) -> None:
        p = self.params
        target = in_port(ctx.blackboard["port2base"], *p.offset_m, -p.pre_insert_m)
        ctx.robot.move_linear(target, p.speed_mps, p.accel_mps2)


class InsertParams(SkillParams):
    """Parameters of :class:`SvmInsert`. A ``model`` file is loaded and checked at mission load;
    the shipped default is checked by the test suite, not at every load (scikit-learn and
    skops take over a second to import)."""

    model: ModelFile | None = param(None, doc="contact model (.skops); default: the one shipped, trained on the cell")
    target_depth_m: float = param(0.0245, unit="m", gt=0, le=0.2, doc="done when the TCP is this deep past the opening")
    free_step_m: float = param(0.003, unit="m", gt=0, le=0.02, doc="step length before the contact zone")
    contact_zone_m: float = param(0.004, unit="m", ge=0, le=0.05, doc="small steps from this far before the opening")
    step_m: float = param(0.001, unit="m", gt=0, le=0.01, doc="step length in contact")
    step_speed_mps: SpeedMps = param(0.02, doc="speed of a step")
    step_accel_mps2: AccelMps2 = param(0.5, doc="acceleration of a step")
    settle_ticks: int = param(3, ge=0, le=100, doc="ticks to wait after a step before reading the wrench")
    average_ticks: int = param(3, ge=1, le=100, doc="wrench readings averaged per decision")
    correction_m: float = param(0.0002, unit="m", gt=0, le=0.005, doc="the minimum lateral correction step")
    contact_force_n: ForceN = param(2.0, doc="below this |F| there is no contact: advance")
    max_axial_force_n: ForceN = param(25.0, doc="push above this counts as blocked")
    relieve_m: float = param(0.0005, unit="m", ge=0, le=0.005, doc="back off along the axis when blocked")
    max_corrections: int = param(25, ge=1, le=1000, doc="'jammed' after this many corrections without progress")
    progress_m: float = param(0.0005, unit="m", gt=0, le=0.01, doc="depth gain that counts as progress")
    max_force_n: ForceN = param(80.0, doc="'force_limit' above this |F|")
    tare_at_start: bool = param(True, doc="the wrench of the first decision (the plug still in free space in front of "
                                          "the socket) is the zero of every later one: F/T drift and bias removed")
    search_radius_m: float = param(0.0, unit="m", ge=0, le=0.02,
                                   doc="spiral search out to this radius when the plug presses flat on the face "
                                       "(0: off, the paper's strategy only)")
    search_pitch_m: float = param(0.001, unit="m", gt=0, le=0.005,
                                  doc="distance between the spiral's turns (below the chamfer's capture width)")
    search_step_m: float = param(0.0007, unit="m", gt=0, le=0.005, doc="distance between spiral points")
    flat_ratio: float = param(0.25, gt=0, le=1.0,
                              doc="contact is flat (no lateral cue) when |Fxy| < this x the push")


class _Phase(Enum):
    MOVING = 1
    SETTLING = 2
    SAMPLING = 3


class SvmInsert(Skill[InsertParams]):
    """Advance in small steps while the contact classifier says advance; otherwise correct
    up/down/left/right by the minimum step, chosen from the signs and magnitudes of Fx and Fy
    (the paper's strategy). 'inserted' at the preset depth; 'jammed' after max_corrections
    without progress; 'force_limit' above max_force_n."""

    name = "svm_insert"
    Params = InsertParams
    outcomes = ("inserted", "jammed", "force_limit")
    failures = ("jammed", "force_limit")
    reads = ("port2base",)

    @classmethod
    def preload(cls, params: BaseModel) -> None:
        """Load the contact model (scikit-learn, skops: about 1.3 s the first time) before the run."""
        assert isinstance(params, InsertParams)
        contact_model(params.model or default_model_path())

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        return {}, {"port2base": _nominal_port()}

    @classmethod
    def guarded_motions(cls, params: BaseModel) -> list[GuardedMotion]:
        """Each step is an unguarded move the skill watches in tick (max_force_n): its push into
        contact is bounded by the longest step."""
        assert isinstance(params, InsertParams)
        step = max(params.free_step_m, params.step_m)
        return [GuardedMotion(params.step_speed_mps, params.max_force_n, "tick", "step_speed_mps", travel_m=step)]

    def start(self, ctx: SkillContext) -> None:
        p = self.params
        model = contact_model(p.model or default_model_path())
        self._normalizers = model.normalizers_
        self._gate = model.fast_gate()
        self._port = np.asarray(ctx.blackboard["port2base"], float)
        x, y, z = tcp_in_port(ctx.robot.state(), self._port)
        self._cmd = np.array([x, y, z])
        self._best_depth = z
        self._stalled = 0
        self._corrections = 0
        self._samples: list[np.ndarray] = []
        self._wait = 0
        self._phase = _Phase.SAMPLING
        self._spiral: Spiral | None = None
        self._zero: np.ndarray | None = None  # the free-space wrench (tare_at_start)
        self._spiral_at = np.zeros(3)  # where the flat contact was met (commanded, port frame)

    def tick(self, ctx: SkillContext) -> Status:
        p = self.params
        state = ctx.robot.state()
        if force_norm(state) > p.max_force_n:
            ctx.robot.stop()
            return Done("force_limit", f"|F| = {force_norm(state):.1f} N > {p.max_force_n:g} N at depth "
                                       f"{tcp_in_port(state, self._port)[2] * 1000:.1f} mm")
        if self._phase is _Phase.MOVING:
            if state.motion is MotionStatus.MOVING:
                return RUNNING
            done = motion_done(state, self.name)
            if done is not None and done.outcome == FAILED:
                return done
            self._phase, self._wait = _Phase.SETTLING, p.settle_ticks
        if self._phase is _Phase.SETTLING:
            if self._wait > 0:
                self._wait -= 1
                return RUNNING
            self._phase, self._samples = _Phase.SAMPLING, []
        self._samples.append(state.wrench_tcp.copy())
        if len(self._samples) < p.average_ticks:
            return RUNNING
        wrench = np.mean(self._samples, axis=0)
        if p.tare_at_start:
            if self._zero is None:
                self._zero = wrench.copy()
            wrench = wrench - self._zero
        return self._decide(ctx, wrench, float(tcp_in_port(state, self._port)[2]))

    def _decide(self, ctx: SkillContext, wrench: np.ndarray, depth: float) -> Status:
        p = self.params
        if depth >= p.target_depth_m:
            return Done("inserted", f"depth {depth * 1000:.1f} mm after {self._corrections} corrections")
        if depth > self._best_depth + p.progress_m:
            self._best_depth, self._stalled, self._spiral = depth, 0, None
        axial_blocked = -wrench[2] > p.max_axial_force_n
        in_contact = float(np.linalg.norm(wrench[:3])) >= p.contact_force_n
        value = self._gate.decision(wrench) if in_contact else 1.0
        advance = (not in_contact or self._gate(wrench) == ADVANCE) and not axial_blocked
        features = wrench_features(wrench[None, :], self._normalizers)[0]
        # one unit per entity: the gate's unitless values, the push (N), the depths and lateral
        # command (mm, socket frame: the commanded x, y are the align offset plus every correction)
        ctx.publish(tm.Scalars("plots/insert/features", features, ("X1 force feature", "X2 moment feature")))
        ctx.publish(tm.Scalars("plots/insert/gate", [value, float(advance)],
                               ("svm decision value", "advance 1 / correct 0")))
        ctx.publish(tm.Scalars("plots/insert/push_n", [-wrench[2]], ("push N",)))
        ctx.publish(tm.Scalars("plots/insert/depth_mm", [self._cmd[2] * 1000, depth * 1000, self._cmd[0] * 1000,
                                                         self._cmd[1] * 1000],
                               ("commanded depth mm", "measured depth mm", "commanded x mm", "commanded y mm")))
        if advance:
            near = self._cmd[2] >= -p.contact_zone_m
            self._cmd[2] = min(self._cmd[2] + (p.step_m if near else p.free_step_m), p.target_depth_m + p.step_m)
        elif p.search_radius_m > 0 and in_contact and -wrench[2] > p.contact_force_n \
                and float(np.hypot(wrench[0], wrench[1])) < p.flat_ratio * -wrench[2]:
            done = self._search(ctx, wrench, depth)
            if done is not None:
                return done
        else:
            self._stalled += 1
            self._corrections += 1
            if self._stalled > p.max_corrections:
                ctx.robot.stop()
                return Done("jammed", f"no progress after {p.max_corrections} corrections at depth "
                                      f"{depth * 1000:.1f} mm (Fx {wrench[0]:.1f} N, Fy {wrench[1]:.1f} N, "
                                      f"push {-wrench[2]:.1f} N)")
            axis = 0 if abs(wrench[0]) >= abs(wrench[1]) else 1
            step = np.zeros(3)
            step[axis] = np.sign(wrench[axis]) * p.correction_m
            if axial_blocked:
                step[2] = -p.relieve_m
            self._cmd += step
            ctx.publish(tm.Scalars("plots/insert/correction", [step[0] * 1000, step[1] * 1000],
                                   ("correction dx mm", "correction dy mm")))
        target = in_port(self._port, *self._cmd)
        ctx.robot.move_linear(target, p.step_speed_mps, p.step_accel_mps2)
        self._phase = _Phase.MOVING
        return RUNNING

    def _search(self, ctx: SkillContext, wrench: np.ndarray, depth: float) -> Status | None:
        """Flat on the face: lift off, move to the next point of a spiral around where the flat
        contact began, and step in again there (the next decision); 'jammed' past its radius."""
        p = self.params
        if self._spiral is None:
            self._spiral = Spiral(p.search_pitch_m, p.search_step_m, p.search_radius_m)
            self._spiral_at = self._cmd.copy()
            ctx.log("info", f"flat contact at depth {depth * 1000:.1f} mm (|Fxy| {np.hypot(*wrench[:2]):.1f} N, "
                            f"push {-wrench[2]:.1f} N): spiral search out to {p.search_radius_m * 1000:.1f} mm")
        offset = self._spiral.next()
        if offset is None:
            ctx.robot.stop()
            return Done("jammed", f"spiral search to {p.search_radius_m * 1000:.1f} mm ({self._spiral.points} "
                                  f"points) found no opening at depth {depth * 1000:.1f} mm")
        self._corrections += 1
        self._cmd = self._spiral_at + np.array([offset[0], offset[1], -p.step_m])  # lifted one step
        ctx.publish(tm.Scalars("plots/insert/search_mm", [offset[0] * 1000, offset[1] * 1000],
                               ("spiral dx mm", "spiral dy mm")))
        return None

    def stop(self, ctx: SkillContext) -> None:
        stop_if_moving(ctx.robot)
