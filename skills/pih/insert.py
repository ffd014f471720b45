"""``dmp_insert``: the demonstrated insertion replayed as a Cartesian DMP in the estimated hole
frame, tracking the demonstrated wrench (admittance), slowed by phase stopping, with the offset
learned in earlier runs added (iterative learning; the store is updated after a success).

Phases: approach (a straight move to a point ``approach_clearance_m`` behind the DMP's start,
then to the start), settle, DMP execution (one velocity command per tick, :mod:`skills.pih.control`),
done when the DMP time passed the demonstration's and the TCP reached the goal depth.
"""

from __future__ import annotations

import math
from enum import Enum
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, BaseModel, ValidationInfo, model_validator

from executive import telemetry as tm
from executive.params import AccelMps2, ForceN, MissionFile, SpeedMps, StrictModel, param
from executive.skill import RUNNING, Done, GuardedMotion, Skill, SkillContext, SkillParams, Status
from hardware.errors import LimitViolation
from hardware.interface import MotionStatus
from hardware.transforms import invert, translation
from skills.common import force_norm, motion_done, stop_if_moving
from skills.pih.control import ControlGains, DmpController, OffsetTable
from skills.pih.demo_file import DemoFileError, Demonstration, load_demonstration
from skills.pih.dmp import CartesianDmp
from skills.pih.learning import LearningFileError, LearningState, load_learning, save_learning
from skills.pih.servo import PoseServo, ServoGains

LEARNING_DT_S = 0.04
DEFAULT_PERIOD_S = 0.008  #: the first tick's period (later ones are measured on the run's clock)


@lru_cache(maxsize=8)
def demonstration(path: str) -> Demonstration:
    """A demonstration file, read and checked once. ValueError with file:line."""
    try:
        return load_demonstration(path)
    except DemoFileError as exc:
        raise ValueError(f"expected a demonstration (chargehand demo record), found '{path}': {exc}") from None


@lru_cache(maxsize=8)
def fitted_dmp(path: str, basis_per_s: float) -> CartesianDmp:
    """The DMP fitted to a demonstration file (fitted once per process)."""
    demo = demonstration(path)
    return CartesianDmp(basis_per_s).fit(demo.t_s, demo.position_m, demo.q_xyzw)


def _demo_ok(path: str) -> str:
    demonstration(path)
    return path


def _output_path(value: str, info: ValidationInfo) -> str:
    base = (info.context or {}).get("mission_dir")
    path = Path(value).expanduser()
    if not path.is_absolute() and base is not None:
        path = Path(base) / path
    path = path.resolve()
    if path.exists() and not path.is_file():
        raise ValueError(f"expected a file path, found a directory at {path}")
    return str(path)


DemoFile = Annotated[MissionFile, AfterValidator(_demo_ok)]
OutputFile = Annotated[str, AfterValidator(_output_path)]


class LearningParams(StrictModel):
    """Where and how the offsets learned over runs are kept (docs/peg_in_hole.md)."""

    file: OutputFile | None = param(None, doc="learning store (YAML; relative to the mission file; null: no learning)")
    update: bool = param(True, doc="add this run's correction to the store after a success")
    gain: float = param(0.6, gt=0, le=1.0, doc="share of this run's correction added to the learned offset")
    task: str | None = param(None, doc="the task name in the store (default: the demonstration's task)")


class DmpInsertParams(SkillParams):
    demonstration: DemoFile = param(doc="the demonstration (CSV + YAML header from chargehand demo record)")
    hole_key: str = param("hole2base", doc="blackboard key of the estimated hole pose (4x4, base)")
    basis_per_s: float = param(25.0, gt=2, le=200, doc="DMP basis functions per second of demonstration")
    approach_speed_mps: SpeedMps = param(0.1, doc="speed of the approach to the DMP's start")
    approach_accel_mps2: AccelMps2 = param(0.5, doc="acceleration of the approach")
    approach_clearance_m: float = param(0.04, unit="m", ge=0, le=0.3,
                                        doc="approach via a point this far behind the start")
    settle_s: float = param(0.2, unit="s", ge=0, le=5, doc="wait at the start before the DMP runs")
    max_speed_mps: SpeedMps = param(0.03, doc="fastest TCP speed the DMP execution commands")
    force_gain_mm_per_s_n: float = param(0.5, unit="mm/(s N)", ge=0, le=10,
                                         doc="admittance: speed per N of force error")
    torque_gain_deg_per_s_nm: float = param(1.0, unit="deg/(s N m)", ge=0, le=100,
                                            doc="admittance: turn rate per N m of torque error")
    admittance_return_s: float = param(1.0, unit="s", gt=0.05, le=100,
                                       doc="the admittance offset drifts back to the plan with this time constant")
    alpha_px_per_n2: float = param(0.15, unit="1/N^2", ge=0, le=10, doc="phase stopping on the force error")
    alpha_pose_per_mm2: float = param(0.5, unit="1/mm^2", ge=0, le=100, doc="phase stopping on the tracking error")
    max_offset_mm: float = param(4.0, unit="mm", gt=0, le=20, doc="largest admittance offset")
    max_offset_deg: float = param(4.0, unit="deg", gt=0, le=20, doc="largest admittance turn")
    max_force_n: ForceN = param(50.0, doc="'force_limit' when |F| exceeds this")
    max_lateral_force_n: ForceN = param(30.0, doc="'force_limit' when the force across the hole axis exceeds this")
    goal_tolerance_m: float = param(0.003, unit="m", gt=0, le=0.02,
                                    doc="the DMP's end counts as reached within this of the goal depth")
    seat_speed_mps: SpeedMps = param(0.004, doc="after the DMP: push along the hole axis at this speed to seat")
    seat_force_n: ForceN = param(8.0, doc="'inserted' when the force along the hole axis reaches this (bottomed)")
    seat_travel_m: float = param(0.004, unit="m", ge=0, le=0.02,
                                 doc="seat at most this far past the DMP's goal ('inserted' then too)")
    max_time_factor: float = param(3.0, gt=1, le=20, doc="'stalled' after this many times the demonstration's duration")
    learning: LearningParams = param(LearningParams(), doc="the learning store")
    telemetry_every: int = param(5, ge=1, le=100, doc="ticks between trajectory and wrench records")

    @model_validator(mode="after")
    def _check(self) -> DmpInsertParams:
        if not self.hole_key.replace("_", "").isalnum():
            raise ValueError(f"hole_key: expected a blackboard key (letters, digits, _), found {self.hole_key!r}")
        return self


class _Phase(Enum):
    APPROACH = 1
    TO_START = 2
    SETTLE = 3
    RUN = 4
    SEAT = 5


class DmpInsert(Skill[DmpInsertParams]):
    """Insert by replaying the demonstration as a Cartesian DMP in the estimated hole frame,
    tracking its wrench (admittance) with phase stopping and the learned offset; 'inserted' at
    the goal depth; 'force_limit' above max_force_n or max_lateral_force_n; 'stalled' when time
    runs out; 'not_inserted' when the DMP ended short of the goal."""

    name = "dmp_insert"
    Params = DmpInsertParams
    outcomes = ("inserted", "force_limit", "stalled", "not_inserted")
    failures = ("force_limit", "stalled", "not_inserted")

    @classmethod
    def preload(cls, params: BaseModel) -> None:
        """Fit the demonstration's DMP (and import SciPy's filters) before the run."""
        assert isinstance(params, DmpInsertParams)
        fitted_dmp(params.demonstration, params.basis_per_s)

    @classmethod
    def blackboard_reads(cls, params: BaseModel) -> frozenset[str]:
        assert isinstance(params, DmpInsertParams)  # the registry passes this skill's own Params
        return frozenset([params.hole_key])

    @classmethod
    def guarded_motions(cls, params: BaseModel) -> list[GuardedMotion]:
        """The DMP execution may run into the part at up to ``max_speed_mps``; the skill reads
        the force every tick and stops above ``max_force_n``."""
        assert isinstance(params, DmpInsertParams)
        return [GuardedMotion(params.max_speed_mps, params.max_force_n, "tick", "max_speed_mps")]

    @classmethod
    def contract_example(cls) -> tuple[dict, dict]:
        """A short straight demonstration in a temp dir; a hole in front of the mock's TCP."""
        import tempfile

        from skills.pih.demo_file import save_demonstration

        folder = Path(tempfile.mkdtemp(prefix="chargehand-contract-"))
        t = np.arange(0.0, 1.0, 0.008)
        pos = np.column_stack([np.zeros_like(t), np.zeros_like(t), -0.02 + 0.03 * t])
        q = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
        hole = np.array([[0.0, 0.0, 1.0, 0.50], [-1.0, 0.0, 0.0, 0.15], [0.0, -1.0, 0.0, 0.50], [0, 0, 0, 1.0]])
        save_demonstration(folder / "demo.csv", Demonstration(t, pos, q, np.zeros((len(t), 6)), "contract", "round",
                                                               "round", 125.0, hole))
        return {"demonstration": str(folder / "demo.csv"), "approach_clearance_m": 0.0}, {"hole2base": hole}

    # ------------------------------------------------------------------ lifecycle
    def start(self, ctx: SkillContext) -> None:
        p = self.params
        stop_if_moving(ctx.robot)
        demo = demonstration(p.demonstration)
        self._demo = demo
        self._hole2base = np.asarray(ctx.blackboard[p.hole_key], float)
        self._learning, note = self._load_learning(demo)
        if note:
            ctx.log("info", note)
        cycle = self._learning.cycles + 1 if self._learning else 1
        self._cycle = cycle
        offsets = (self._learning.offsets if self._learning and self._learning.offsets is not None
                   else OffsetTable.zeros(demo.duration_s + 10.0, LEARNING_DT_S))
        gains = ControlGains(force_gain_mps_per_n=p.force_gain_mm_per_s_n / 1000,
                             torque_gain_radps_per_nm=math.radians(p.torque_gain_deg_per_s_nm),
                             alpha_px_per_n2=p.alpha_px_per_n2, alpha_pose_per_mm2=p.alpha_pose_per_mm2,
                             max_offset_m=p.max_offset_mm / 1000, max_offset_rad=math.radians(p.max_offset_deg),
                             return_time_s=p.admittance_return_s)
        # the fitted DMP is shared (a rollout's state lives in the controller, not in the DMP)
        dmp = fitted_dmp(p.demonstration, p.basis_per_s)
        self._ctl = DmpController(dmp, self._hole2base, demo.t_s, demo.wrench, offsets, gains)
        self._servo = PoseServo(ServoGains(max_speed_mps=min(p.max_speed_mps, ctx.robot.limits.max_tcp_speed_mps),
                                           accel_mps2=min(1.0, ctx.robot.limits.max_tcp_accel_mps2)))
        self._start = self._ctl.start_tcp2base()
        self._phase = _Phase.APPROACH
        self._t_run = 0.0
        self._seat_m = 0.0  # how far past the DMP goal the seat phase has pushed (m)
        self._peak_n = 0.0
        self._peak_lateral_n = 0.0
        self._ticks = 0
        self._path: list[np.ndarray] = []
        ctx.publish(tm.Scalars("plots/insert/learning_cycle", [float(cycle)], ("cycle",)))
        self._publish_plans(ctx)
        if p.approach_clearance_m > 0:
            ctx.robot.move_linear(self._start @ translation(z_m=-p.approach_clearance_m), p.approach_speed_mps,
                                  p.approach_accel_mps2)
        else:
            self._phase = _Phase.TO_START
            ctx.robot.move_linear(self._start, min(p.approach_speed_mps, 0.03), p.approach_accel_mps2)

    def _load_learning(self, demo: Demonstration) -> tuple[LearningState | None, str]:
        lp = self.params.learning
        if lp.file is None:
            return None, ""
        try:
            return load_learning(lp.file, lp.task or demo.task, demo.sha256)
        except LearningFileError as exc:
            raise ValueError(str(exc)) from None

    def tick(self, ctx: SkillContext) -> Status:
        p = self.params
        state = ctx.robot.state()
        if self._phase in (_Phase.APPROACH, _Phase.TO_START):
            if state.motion is MotionStatus.MOVING:
                return RUNNING
            done = motion_done(state, f"{self.name} approach")
            if done is not None and done.outcome != "succeeded":
                return done
            if self._phase is _Phase.APPROACH:
                self._phase = _Phase.TO_START
                ctx.robot.move_linear(self._start, min(p.approach_speed_mps, 0.03), p.approach_accel_mps2)
                return RUNNING
            self._phase, self._settle_until = _Phase.SETTLE, ctx.now_s() + p.settle_s
            return RUNNING
        if self._phase is _Phase.SETTLE:
            if ctx.now_s() < self._settle_until:
                return RUNNING
            self._phase, self._t0 = _Phase.RUN, ctx.now_s()
            self._last_now = self._t0 - DEFAULT_PERIOD_S
        return self._run(ctx, state)

    def _run(self, ctx: SkillContext, state: Any) -> Status:
        p = self.params
        if state.motion is MotionStatus.PROTECTIVE_STOP:
            return Done("force_limit", f"protective stop at DMP time {self._ctl.state.s:.2f} s: {state.stop_reason}")
        w = state.wrench_tcp
        tcp2hole = invert(self._hole2base) @ state.tcp2base
        f_hole = tcp2hole[:3, :3] @ w[:3]
        force, lateral = force_norm(state), float(np.hypot(f_hole[0], f_hole[1]))
        self._peak_n, self._peak_lateral_n = max(self._peak_n, force), max(self._peak_lateral_n, lateral)
        if force > p.max_force_n or lateral > p.max_lateral_force_n:
            ctx.robot.stop()
            which = f"|F| {force:.1f} N > {p.max_force_n:g} N" if force > p.max_force_n else \
                f"lateral {lateral:.1f} N > {p.max_lateral_force_n:g} N"
            return Done("force_limit", f"{which} at DMP time {self._ctl.state.s:.2f} s, depth "
                                       f"{tcp2hole[2, 3] * 1000:.1f} mm")
        now = ctx.now_s()
        dt = now - self._last_now if now > self._last_now else DEFAULT_PERIOD_S
        self._last_now = now
        # in the seat push the admittance holds: backing off along the axial force it builds would
        # cancel the push (the target then had to travel 2-3 mm past the bottom to reach the seat force)
        target, ff = self._ctl.tick(dt, state.tcp2base, w, hold_admittance=self._phase is _Phase.SEAT)
        if self._phase is _Phase.SEAT:
            if abs(float(f_hole[2])) >= p.seat_force_n or self._seat_m >= p.seat_travel_m:
                ctx.robot.stop()
                return self._succeed(ctx, ctx.now_s() - self._t0, float(tcp2hole[2, 3]))
            target = self._seat_target(dt, target)
        try:
            self._servo.command(ctx.robot, target, ff)
        except LimitViolation as exc:
            ctx.robot.stop()
            return Done("failed", f"velocity command refused: {exc}")
        self._ticks += 1
        if self._ticks % p.telemetry_every == 0:
            self._publish_tick(ctx, state, target)
        elapsed = ctx.now_s() - self._t0
        goal_depth = float(self._ctl.dmp.goal_position[2])
        if self._ctl.finished() and self._phase is _Phase.RUN:
            if tcp2hole[2, 3] >= goal_depth - p.goal_tolerance_m and self._servo.last_error_m < 0.0007:
                if p.seat_travel_m <= 0:
                    ctx.robot.stop()
                    return self._succeed(ctx, elapsed, tcp2hole[2, 3])
                self._phase, self._seat_m = _Phase.SEAT, 0.0
                return RUNNING
            if self._ctl.state.s > self._ctl.duration_s + 2.0:
                ctx.robot.stop()
                return Done("not_inserted", f"the DMP ended {(goal_depth - tcp2hole[2, 3]) * 1000:.1f} mm short of "
                                            f"the goal depth {goal_depth * 1000:.1f} mm")
        if elapsed > p.max_time_factor * self._ctl.duration_s:
            ctx.robot.stop()
            return Done("stalled", f"{elapsed:.1f} s, more than {p.max_time_factor:g} x the demonstration's "
                                   f"{self._ctl.duration_s:.1f} s (DMP time {self._ctl.state.s:.1f} s)")
        return RUNNING

    def _seat_target(self, dt_s: float, target: np.ndarray) -> np.ndarray:
        """After the DMP's goal: the target pushed on along the hole axis (+z of the hole frame)
        at the seat speed, until the axial force says the peg is at the bottom or the seat travel
        is used up. The demonstration's goal depth carries the grasp error of its own run; this
        absorbs the difference (a few mm), as a person pressing the peg home would."""
        p = self.params
        self._seat_m = min(p.seat_travel_m, self._seat_m + p.seat_speed_mps * dt_s)
        return self._hole2base @ translation(z_m=self._seat_m) @ invert(self._hole2base) @ target

    def _succeed(self, ctx: SkillContext, elapsed: float, depth: float) -> Done:
        p = self.params
        ctl = self._ctl
        rms = ctl.rms_force_error_n()
        entry = {"cycle": self._cycle, "execution_time_s": elapsed, "demonstration_time_s": ctl.duration_s,
                 "rms_force_error_n": rms, "peak_force_n": self._peak_n, "peak_lateral_force_n": self._peak_lateral_n}
        ctx.publish(tm.Scalars("plots/insert/result", [elapsed, ctl.duration_s, rms, self._peak_n],
                               ("execution s", "demonstration s", "rms force error N", "peak N")))
        ctx.publish(tm.Text("executive/log", f"{self.name}: cycle {self._cycle}", fields=entry))
        note = ""
        if self._learning is not None and p.learning.update and p.learning.file is not None:
            self._learning.offsets = ctl.learned_next(p.learning.gain)
            self._learning.cycles = self._cycle
            self._learning.history.append(entry)
            try:
                save_learning(p.learning.file, self._learning)
                note = f"; learned offset saved ({p.learning.file}, cycle {self._cycle})"
            except LearningFileError as exc:
                ctx.log("warning", str(exc))
        return Done("inserted", f"cycle {self._cycle}: {elapsed:.2f} s (demonstration {ctl.duration_s:.2f} s), depth "
                                f"{depth * 1000:.1f} mm, RMS force error {rms:.2f} N, peak {self._peak_n:.1f} N "
                                f"(lateral {self._peak_lateral_n:.1f} N){note}")

    # ------------------------------------------------------------------ telemetry
    def _publish_plans(self, ctx: SkillContext) -> None:
        demo, h = self._demo, self._hole2base
        step = max(1, len(demo.t_s) // 400)
        demo_base = demo.position_m[::step] @ h[:3, :3].T + h[:3, 3]
        ctx.publish(tm.LineStrip3D("world/trajectory/demonstrated", demo_base, color_rgb=(120, 220, 120)))
        ctl = self._ctl
        times, ys, rots = ctl.dmp.rollout(0.05)
        planned = np.array([ctl.plan_in_hole(s, _state(y, r))[:3, 3] for s, y, r in zip(times, ys, rots, strict=True)])
        ctx.publish(tm.LineStrip3D("world/trajectory/planned", planned @ h[:3, :3].T + h[:3, 3],
                                   color_rgb=(255, 160, 40)))

    def _publish_tick(self, ctx: SkillContext, state: Any, target: np.ndarray) -> None:
        rec = self._ctl.records[-1]
        self._path.append(state.tcp2base[:3, 3].copy())
        if len(self._path) > 2000:
            self._path = self._path[::2]
        ctx.publish(tm.Scalars("plots/insert/force_n", rec.wrench[:3], ("Fx", "Fy", "Fz")))
        ctx.publish(tm.Scalars("plots/insert/force_reference_n", rec.reference[:3], ("Fx demo", "Fy demo", "Fz demo")))
        ctx.publish(tm.Scalars("plots/insert/torque_nm", rec.wrench[3:], ("Mx", "My", "Mz")))
        ctx.publish(tm.Scalars("plots/insert/torque_reference_nm", rec.reference[3:],
                               ("Mx demo", "My demo", "Mz demo")))
        ctx.publish(tm.Scalars("plots/insert/phase", [rec.phase, rec.s / self._ctl.duration_s, rec.speed],
                               ("phase x", "DMP time / duration", "phase speed")))
        ctx.publish(tm.Scalars("plots/insert/admittance", [*(rec.delta[:3] * 1000), *np.degrees(rec.delta[3:])],
                               ("dx mm", "dy mm", "dz mm", "rx deg", "ry deg", "rz deg")))
        ctx.publish(tm.Transform("world/trajectory/target", target, axis_length_m=0.02))
        if len(self._path) > 1 and self._ticks % (5 * self.params.telemetry_every) == 0:
            ctx.publish(tm.LineStrip3D("world/trajectory/executed", np.array(self._path), color_rgb=(80, 160, 255)))

    def stop(self, ctx: SkillContext) -> None:
        robot = ctx.robot
        if robot.state().motion is MotionStatus.MOVING:
            robot.stop()


def _state(y: np.ndarray, rot: np.ndarray) -> Any:
    from skills.pih.dmp import DmpState

    return DmpState(0.0, 1.0, y, np.zeros(3), rot, np.zeros(3))
