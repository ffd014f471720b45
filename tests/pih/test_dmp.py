"""The Cartesian DMP: it reproduces a demonstration, converges to its goal, and phase stopping
(running DMP time slower) keeps the path while stretching the time."""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial.transform import Rotation

from skills.pih.dmp import CartesianDmp


def demo(n: int = 1000, dt: float = 0.008) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth tilted approach, a turn upright and a descent (hole frame, m)."""
    t = np.arange(n) * dt
    u = t / t[-1]
    s = u ** 3 * (10 - 15 * u + 6 * u * u)
    pos = np.column_stack([0.002 * np.sin(math.pi * s), 0.004 * (1 - s), -0.02 + 0.04 * s])  # ends at rest
    tilt = np.radians(20.0) * (1 - s)
    q = Rotation.from_rotvec(np.column_stack([tilt, 0.2 * tilt, 0.0 * tilt])).as_quat()
    return t, pos, q


def test_it_reproduces_the_demonstration():
    t, pos, q = demo()
    dmp = CartesianDmp().fit(t, pos, q)
    times, ys, rots = dmp.rollout(0.008)
    k = len(t)
    assert np.abs(ys[:k] - pos).max() < 2e-4
    angle = Rotation.from_matrix(rots[:k]) * Rotation.from_quat(q).inv()
    assert np.degrees(angle.magnitude()).max() < 0.2
    assert np.allclose(times[k - 1], t[-1], atol=0.01)


def test_it_converges_to_the_goal_and_rests():
    t, pos, q = demo()
    dmp = CartesianDmp().fit(t, pos, q)
    st = dmp.start()
    dmp.step(st, t[-1] + 3.0)
    assert np.linalg.norm(st.y - pos[-1]) < 1e-4
    assert np.linalg.norm(st.z) / dmp.tau_s < 1e-3
    assert Rotation.from_matrix(st.rot @ Rotation.from_quat(q[-1]).as_matrix().T).magnitude() < 1e-3


def test_phase_stopping_keeps_the_path():
    """Twice as many steps of half the DMP time land on the same states: slowing the phase
    slows the motion along the same path."""
    t, pos, q = demo()
    dmp = CartesianDmp().fit(t, pos, q)
    fast, slow = dmp.start(), dmp.start()
    for _ in range(400):
        dmp.step(fast, 0.008)
        dmp.step(slow, 0.004)
        dmp.step(slow, 0.004)
    assert np.abs(fast.y - slow.y).max() < 2e-5 and abs(fast.s - slow.s) < 1e-9


def test_a_dmp_without_forcing_is_a_critically_damped_spring():
    t, pos, q = demo()
    dmp = CartesianDmp().fit(t, pos, q)
    dmp.weights_[:] = 0.0
    st = dmp.start()
    gaps = []
    for _ in range(300):
        dmp.step(st, 0.05)
        gaps.append(float(np.linalg.norm(st.y - dmp.goal_position)))
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(gaps))  # no overshoot
    assert gaps[-1] < 1e-5


def test_past_its_end_the_shipped_square_demonstrations_dmp_stays_at_its_goal():
    """The forcing term ends with the demonstration: before, the last basis function's weight
    (thousands, fitted to the last samples) carried the rollout 4 mm off the goal 0.3 s past
    tau and 60 mm after 1.4 s, which pulled the square peg out of its seat."""
    from pathlib import Path

    from skills.pih.demo_file import load_demonstration

    d = load_demonstration(Path(__file__).resolve().parents[2] / "missions" / "assets" / "pih_square_demo.csv")
    dmp = CartesianDmp().fit(d.t_s, d.position_m, d.q_xyzw)
    assert not np.any(dmp.forcing(float(dmp.centres_[-1]) * 0.99))
    times, ys, _ = dmp.rollout(0.008, extra_s=1.5)
    assert np.abs(ys[times >= dmp.tau_s] - dmp.goal_position).max() < 5e-4
