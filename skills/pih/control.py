"""Force-adaptive DMP execution (the paper's section II-C, after Nemec et al. 2013): the
demonstrated trajectory replayed in the estimated hole frame while tracking the demonstrated
wrench, slowed by phase stopping, with a learned offset from earlier runs.

Per control tick, with ``s`` the DMP time (seconds of the demonstration)::

    e       = W_measured - W_demonstrated(s)              (TCP frame, N and N m; then the hole frame)
    ds/dt   = 1 / (1 + alpha_px |e_F|^2 + alpha_pose |e_pose|^2)   (phase stopping; e_pose in mm)
    d(delta)/dt = K e_hole - delta / T_return              (admittance: move along the excess force,
                                                            drift back to the plan when it is gone)
    target  = hole2base @ offset(DMP(s), learned(s) + delta)

``delta`` (6,: m, rad, hole frame) is what this run had to correct; :meth:`DmpController.learned`
returns ``learned + gain * delta`` sampled on the learning grid for the next run (iterative
learning: the correction measured in one run is added to the trajectory of the next).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hardware.transforms import invert
from skills.pih.dmp import CartesianDmp, DmpState
from skills.pih.frames import apply_offset, wrench_in

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ControlGains:
    """Gains of the execution (units in the names)."""

    force_gain_mps_per_n: float = 0.0005
    torque_gain_radps_per_nm: float = 0.02
    alpha_px_per_n2: float = 0.15
    alpha_pose_per_mm2: float = 0.5
    max_offset_m: float = 0.004
    max_offset_rad: float = math.radians(4.0)
    force_deadband_n: float = 0.3
    torque_deadband_nm: float = 0.02
    return_time_s: float = 1.0


@dataclass
class TickRecord:
    """One tick of an execution (for learning, telemetry and figures)."""

    t_s: float
    s: float
    phase: float
    speed: float
    delta: FloatArray
    force_error_n: float
    wrench: FloatArray
    reference: FloatArray


@dataclass
class OffsetTable:
    """A 6-vector offset (m, rad; hole frame) per DMP time sample ``s = i * dt_s``."""

    dt_s: float
    values: FloatArray  # (K, 6)

    @classmethod
    def zeros(cls, duration_s: float, dt_s: float) -> OffsetTable:
        return cls(dt_s, np.zeros((math.ceil(duration_s / dt_s) + 1, 6)))

    def at(self, s: float) -> FloatArray:
        """Linear interpolation at DMP time ``s`` (held beyond the ends)."""
        k = len(self.values)
        u = min(max(s / self.dt_s, 0.0), k - 1.0)
        i = min(int(u), k - 2) if k > 1 else 0
        f = u - i
        if k == 1:
            return self.values[0].copy()
        return (1 - f) * self.values[i] + f * self.values[i + 1]


@dataclass
class DmpController:
    """Runs one execution. ``hole2base`` is the estimated hole pose; ``reference_t_s`` and
    ``reference_wrench`` (N, 6) the demonstrated wrench over DMP time; ``learned`` the offsets
    of earlier runs."""

    dmp: CartesianDmp
    hole2base: FloatArray
    reference_t_s: FloatArray
    reference_wrench: FloatArray
    learned: OffsetTable
    gains: ControlGains = field(default_factory=ControlGains)
    state: DmpState = field(init=False)
    delta: FloatArray = field(init=False)
    records: list[TickRecord] = field(init=False)

    def __post_init__(self) -> None:
        self.state = self.dmp.start()
        self.delta = np.zeros(6)
        self.records = []
        self._base2hole = invert(np.asarray(self.hole2base, float))
        self._t = 0.0
        self._last_target: FloatArray | None = None

    @property
    def duration_s(self) -> float:
        """The demonstration's duration (DMP time at the goal), s."""
        return self.dmp.tau_s

    def reference(self, s: float) -> FloatArray:
        """The demonstrated wrench (6,) at DMP time ``s`` (TCP frame)."""
        t = self.reference_t_s
        return np.array([np.interp(s, t, self.reference_wrench[:, j]) for j in range(6)])

    def plan_in_hole(self, s: float, state: DmpState | None = None) -> FloatArray:
        """The planned TCP pose (4, 4) in the hole frame at DMP time ``s`` (no admittance)."""
        st = state or self.state
        pose = np.eye(4)
        pose[:3, :3] = st.rot
        pose[:3, 3] = st.y
        return apply_offset(pose, self.learned.at(s))

    def start_tcp2base(self) -> FloatArray:
        """Where the execution starts: the DMP start with the learned offset, in base."""
        return self.hole2base @ self.plan_in_hole(0.0, self.dmp.start())

    def tick(self, dt_s: float, tcp2base: FloatArray, wrench_tcp: FloatArray,
             hold_admittance: bool = False) -> tuple[FloatArray, FloatArray]:
        """One control period: returns the TCP target (4, 4) in base and its feed-forward twist
        (6,) in base. ``hold_admittance``: keep the admittance offset as it is (a push that
        wants the force, like the seat, must not be backed off from). Non-blocking."""
        g = self.gains
        s = self.state.s
        ref = self.reference(s)
        err = np.asarray(wrench_tcp, float) - ref
        tcp2hole = self._base2hole @ tcp2base
        err_hole = wrench_in(err, tcp2hole[:3, :3])
        pose_err_mm = 0.0
        if self._last_target is not None:
            pose_err_mm = float(np.linalg.norm(self._last_target[:3, 3] - tcp2base[:3, 3])) * 1000
        f_err = float(np.linalg.norm(err[:3]))
        speed = 1.0 / (1.0 + g.alpha_px_per_n2 * f_err ** 2 + g.alpha_pose_per_mm2 * pose_err_mm ** 2)
        ds = dt_s * speed
        # admittance: integrate the excess wrench (with a deadband against the sensor noise)
        f = _deadband(err_hole[:3], g.force_deadband_n)
        m = _deadband(err_hole[3:], g.torque_deadband_nm)
        rate = np.concatenate([g.force_gain_mps_per_n * f, g.torque_gain_radps_per_nm * m])
        before = self.delta.copy()
        if not hold_admittance:
            self.delta = self.delta + dt_s * (rate - self.delta / g.return_time_s)
        self.delta[:3] = _clip_norm(self.delta[:3], g.max_offset_m)
        self.delta[3:] = _clip_norm(self.delta[3:], g.max_offset_rad)
        prev = self.plan_in_hole(s)
        into = min(ds, max(0.0, self.duration_s - s))
        if into > 0:
            self.dmp.step(self.state, into)
        self.state.s += ds - into  # past the end the plan holds the DMP's pose at tau (the goal)
        self._t += dt_s
        planned = self.plan_in_hole(self.state.s)
        target_hole = apply_offset(planned, self.delta)
        target = self.hole2base @ target_hole
        rot = self.hole2base[:3, :3]
        dv = (planned[:3, 3] - prev[:3, 3]) / dt_s + (self.delta[:3] - before[:3]) / dt_s
        ff = np.concatenate([rot @ dv, np.zeros(3)])
        self._last_target = target
        self.records.append(TickRecord(self._t, self.state.s, self.state.x, speed, self.delta.copy(), f_err,
                                       np.asarray(wrench_tcp, float).copy(), ref))
        return target, ff

    def finished(self) -> bool:
        """True once the DMP time passed the demonstration's duration."""
        return self.state.s >= self.duration_s

    def learned_next(self, gain: float, smooth_s: float = 0.2) -> OffsetTable:
        """The offsets for the next run: ``learned + gain * Q(delta)(s)`` on the learning grid,
        ``Q`` a moving average over +-``smooth_s`` of DMP time (the ILC's Q-filter: what one run
        corrected is learned, its sensor noise is not)."""
        table = self.learned
        if not self.records:
            return OffsetTable(table.dt_s, table.values.copy())
        s = np.array([r.s for r in self.records])
        d = np.array([r.delta for r in self.records])
        grid = np.arange(len(table.values)) * table.dt_s
        added = np.column_stack([np.interp(grid, s, d[:, j]) for j in range(6)])
        half = max(0, round(smooth_s / table.dt_s))
        if half:
            kernel = np.ones(2 * half + 1) / (2 * half + 1)
            padded = np.pad(added, ((half, half), (0, 0)), mode="edge")
            added = np.column_stack([np.convolve(padded[:, j], kernel, mode="valid") for j in range(6)])
        return OffsetTable(table.dt_s, table.values + gain * added)

    def rms_force_error_n(self) -> float:
        """RMS of |F - F_demonstrated| over the execution, N."""
        if not self.records:
            return 0.0
        return float(np.sqrt(np.mean([r.force_error_n ** 2 for r in self.records])))


def _deadband(v: FloatArray, width: float) -> FloatArray:
    norm = float(np.linalg.norm(v))
    if norm <= width:
        return np.zeros_like(v)
    return v * (1 - width / norm)


def _clip_norm(v: FloatArray, limit: float) -> FloatArray:
    norm = float(np.linalg.norm(v))
    return v if norm <= limit else v * (limit / norm)
