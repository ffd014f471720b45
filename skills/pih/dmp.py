"""Cartesian Dynamic Movement Primitives: position (Ijspeert et al. 2013) and orientation as a
rotation (Ude, Nemec, Petric, Morimoto 2014), fitted to one demonstration.

In DMP time ``s`` (seconds of the demonstration; the caller decides how fast ``s`` runs, which
is how phase stopping is applied: ``ds = dt / (1 + alpha_px |e|^2)`` slows the canonical and the
transformation systems together, so the path stays the demonstrated one)::

    tau dx/ds   = -alpha_x x                                       (canonical system)
    tau dz/ds   = alpha_z (beta_z (g - y) - z) + f_p(x),  tau dy/ds = z
    tau deta/ds = alpha_z (beta_z log(g R^T) - eta) + f_o(x), dR/ds = [eta / tau]x R
    f(x)        = x sum_i w_i psi_i(x) / sum_i psi_i(x),  psi_i = exp(-h_i (x - c_i)^2)

``tau`` is the demonstration's duration, ``log(g R^T)`` the rotation vector from the current to
the goal orientation; rotations and positions are in the frame of the demonstration (here the
hole frame). Basis centres are spaced evenly in time. Weights by ridge regression.

Why not the ``movement-primitives`` package: its 0.9.1 release ships only as source and compiles
a Cython extension at install (about 60 s here, which pushes ``make demo`` past two minutes from
a clean clone), its phase is a closed-form function of time (phase stopping would mean
re-scaling its ``dt_`` every step), and the force feedback and learning terms live outside a DMP
anyway. The equations are the same as its ``CartesianDMP`` (docs/peg_in_hole.md compares the
two on a demonstration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]
END_PHASE_MARGIN = 0.999  #: the forcing term ends at this fraction of the last basis centre's phase


@dataclass(frozen=True)
class DmpGains:
    """Gains of the systems (critically damped: ``beta_z = alpha_z / 4``); ``alpha_x`` makes
    the phase reach ``exp(-alpha_x)`` (1 %) at ``s = tau``."""

    alpha_z: float = 25.0
    beta_z: float = 6.25
    alpha_x: float = 4.6


@dataclass
class DmpState:
    """State of a rollout: DMP time ``s`` (s), phase ``x``, position ``y`` (3,) m, scaled
    velocity ``z = tau dy/ds`` (3,), orientation ``rot`` (3, 3), scaled angular velocity
    ``eta = tau omega`` (3,) in the DMP frame."""

    s: float
    x: float
    y: FloatArray
    z: FloatArray
    rot: FloatArray
    eta: FloatArray

    def velocity(self, tau: float) -> tuple[FloatArray, FloatArray]:
        """Linear (m/s) and angular (rad/s) velocity per second of DMP time."""
        return self.z / tau, self.eta / tau


def _log_rot(r: FloatArray) -> FloatArray:
    """Rotation vector of a rotation matrix (fast path for the per-step use)."""
    c = (r[0, 0] + r[1, 1] + r[2, 2] - 1.0) / 2.0
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if c > 0.999999:
        return w / 2.0
    if c < -0.99:
        return Rotation.from_matrix(r).as_rotvec()
    angle = math.acos(c)
    return w * (angle / (2.0 * math.sin(angle)))


def _exp_rot(v: FloatArray) -> FloatArray:
    """Rotation matrix of a rotation vector (Rodrigues)."""
    angle = math.sqrt(float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    if angle < 1e-9:
        return np.eye(3) + k
    return np.eye(3) + (math.sin(angle) / angle) * k + ((1.0 - math.cos(angle)) / angle ** 2) * (k @ k)


class CartesianDmp:
    """A Cartesian DMP. ``fit`` it to a demonstration, then ``start`` and ``step`` a rollout.

    Args:
        basis_per_s: basis functions per second of demonstration (at least 20 in all).
        gains: the systems' gains.
        regularization: ridge coefficient of the weight regression.
        substep_s: largest integration step in DMP time, s.
    """

    def __init__(self, basis_per_s: float = 25.0, gains: DmpGains | None = None, regularization: float = 1e-8,
                 substep_s: float = 0.004) -> None:
        self.basis_per_s = basis_per_s
        self.gains = gains or DmpGains()
        self.regularization = regularization
        self.substep_s = substep_s
        self.tau_s = 0.0
        self.start_position = np.zeros(3)
        self.goal_position = np.zeros(3)
        self.start_rot = np.eye(3)
        self.goal_rot = np.eye(3)
        self.weights_: FloatArray = np.zeros((0, 6))
        self.centres_: FloatArray = np.zeros(0)
        self.widths_: FloatArray = np.zeros(0)

    # ------------------------------------------------------------------ fit
    def _features(self, x: FloatArray) -> FloatArray:
        psi = np.exp(-self.widths_ * (np.asarray(x)[..., None] - self.centres_) ** 2)
        return psi * np.asarray(x)[..., None] / (psi.sum(axis=-1, keepdims=True) + 1e-300)

    def fit(self, t_s: FloatArray, position_m: FloatArray, q_xyzw: FloatArray) -> CartesianDmp:
        """Fit to samples: times (N,) s, positions (N, 3) m, unit quaternions (N, 4). Returns self."""
        t = np.asarray(t_s, float) - float(t_s[0])
        p = np.asarray(position_m, float)
        n = len(t)
        if n < 10 or t[-1] <= 0:
            raise ValueError(f"expected at least 10 samples over a positive duration, found {n} over {t[-1]:.3f} s")
        g = self.gains
        tau = float(t[-1])
        self.tau_s = tau
        dt = float(np.median(np.diff(t)))
        window = min(n - (1 - n % 2), max(5, round(0.06 / dt) | 1))
        rots = Rotation.from_quat(q_xyzw)
        # smooth positions, and rotations as rotation vectors relative to the start (small angles)
        r0 = rots[0]
        rel = (rots * r0.inv()).as_rotvec()
        from scipy.signal import savgol_filter  # 0.5 s of imports: on first use

        p_s = savgol_filter(p, window, 3, axis=0)
        rel_s = savgol_filter(rel, window, 3, axis=0)
        rots_s = Rotation.from_rotvec(rel_s) * r0
        v = np.asarray(np.gradient(p_s, t, axis=0))
        a = np.asarray(np.gradient(v, t, axis=0))
        mats = rots_s.as_matrix()
        omega = np.zeros((n, 3))
        step = Rotation.from_matrix(mats[1:] @ np.transpose(mats[:-1], (0, 2, 1))).as_rotvec() / np.diff(t)[:, None]
        omega[1:-1] = (step[1:] + step[:-1]) / 2
        omega[0], omega[-1] = step[0], step[-1]
        alpha_dot = np.asarray(np.gradient(omega, t, axis=0))
        self.start_position, self.goal_position = p_s[0].copy(), p_s[-1].copy()
        self.start_rot, self.goal_rot = mats[0].copy(), mats[-1].copy()
        err_o = Rotation.from_matrix(self.goal_rot @ np.transpose(mats, (0, 2, 1))).as_rotvec()
        f_p = tau ** 2 * a - g.alpha_z * (g.beta_z * (self.goal_position - p_s) - tau * v)
        f_o = tau ** 2 * alpha_dot - g.alpha_z * (g.beta_z * err_o - tau * omega)
        m = max(20, math.ceil(self.basis_per_s * tau))
        self.centres_ = np.exp(-g.alpha_x * np.linspace(0.0, 1.0, m))
        gaps = np.abs(np.diff(self.centres_))
        self.widths_ = 1.0 / (np.concatenate([gaps, gaps[-1:]]) ** 2) * 0.5
        x = np.exp(-g.alpha_x * t / tau)
        phi = self._features(x)
        lhs = phi.T @ phi + self.regularization * np.trace(phi.T @ phi) / m * np.eye(m)
        self.weights_ = np.linalg.solve(lhs, phi.T @ np.column_stack([f_p, f_o]))
        return self

    # ------------------------------------------------------------------ rollout
    def start(self, position_m: FloatArray | None = None, rot: FloatArray | None = None) -> DmpState:
        """The state at ``s = 0``, at rest, at the fitted start (or the given pose)."""
        y = self.start_position if position_m is None else np.asarray(position_m, float)
        r = self.start_rot if rot is None else np.asarray(rot, float)
        return DmpState(0.0, 1.0, y.copy(), np.zeros(3), r.copy(), np.zeros(3))

    def forcing(self, x: float) -> FloatArray:
        """The forcing term (6,) at phase ``x``: position, then orientation; zero past the
        demonstration's end (``x`` below the last basis centre, ``s > tau``), where the DMP is
        its spring-damper settling on the goal. Without that cut the normalized basis hands the
        whole mixture to the last basis function, whose weight fits only the last samples
        (thousands, either sign), and the rollout runs away from the goal (measured on the square
        demonstration: 4 mm off 0.3 s past ``tau``, 60 mm after 1.4 s)."""
        if len(self.centres_) and x < float(self.centres_[-1]) * END_PHASE_MARGIN:
            return np.zeros(self.weights_.shape[1])
        return self._mixture(x) * x

    def _mixture(self, x: float) -> FloatArray:
        psi = np.exp(-self.widths_ * (x - self.centres_) ** 2)
        return (psi @ self.weights_) / (float(psi.sum()) + 1e-300)

    def step(self, state: DmpState, ds: float) -> DmpState:
        """Advance a state by ``ds`` seconds of DMP time (>= 0), in place; returns it."""
        if ds <= 0:
            return state
        g, tau = self.gains, self.tau_s
        n = max(1, math.ceil(ds / self.substep_s))
        h = ds / n
        for _ in range(n):
            f = self.forcing(state.x)
            dz = (g.alpha_z * (g.beta_z * (self.goal_position - state.y) - state.z) + f[:3]) / tau
            err = _log_rot(self.goal_rot @ state.rot.T)
            deta = (g.alpha_z * (g.beta_z * err - state.eta) + f[3:]) / tau
            state.z = state.z + h * dz
            state.eta = state.eta + h * deta
            state.y = state.y + h * state.z / tau
            state.rot = _exp_rot(h * state.eta / tau) @ state.rot
            state.x *= math.exp(-g.alpha_x * h / tau)
            state.s += h
        return state

    def rollout(self, dt_s: float, extra_s: float = 0.0) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Open-loop rollout from the fitted start: times (K,), positions (K, 3), rotations
        (K, 3, 3), every ``dt_s`` until ``tau + extra_s``."""
        st = self.start()
        times, ys, rs = [0.0], [st.y.copy()], [st.rot.copy()]
        k = math.ceil((self.tau_s + extra_s) / dt_s)
        for _ in range(k):
            self.step(st, dt_s)
            times.append(st.s)
            ys.append(st.y.copy())
            rs.append(st.rot.copy())
        return np.array(times), np.array(ys), np.array(rs)
