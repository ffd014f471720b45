"""Force-adaptive execution: the admittance moves along the excess force, phase stopping slows
the phase when the force error grows, learning adds the measured correction to the next run."""

from __future__ import annotations

import numpy as np

from skills.pih.control import ControlGains, DmpController, OffsetTable
from skills.pih.dmp import CartesianDmp
from tests.pih.test_dmp import demo


def controller(reference_n: float = 0.0) -> DmpController:
    t, pos, q = demo()
    ref = np.zeros((len(t), 6))
    ref[:, 2] = reference_n
    return DmpController(CartesianDmp().fit(t, pos, q), np.eye(4), t, ref, OffsetTable.zeros(t[-1] + 2, 0.04),
                         ControlGains())


def test_phase_speed_falls_with_the_force_error():
    ctl = controller()
    pose = ctl.start_tcp2base()
    ctl.tick(0.008, pose, np.zeros(6))
    free = ctl.records[-1].speed
    ctl.tick(0.008, pose, np.array([0.0, 0.0, -10.0, 0, 0, 0]))
    pushed = ctl.records[-1].speed
    assert free > 0.99 and pushed < 0.3  # 1 / (1 + 0.04 * 10^2) = 0.2
    assert ctl.records[-1].s - ctl.records[-2].s < 0.3 * 0.008


def test_admittance_yields_to_the_excess_force():
    ctl = controller(reference_n=-2.0)  # the demonstration pressed with 2 N along the tool
    pose = ctl.start_tcp2base()
    for _ in range(50):  # pressing with 6 N: 4 N too much, back off along -z
        ctl.tick(0.008, pose, np.array([1.5, 0.0, -6.0, 0, 0, 0]))
    d = ctl.delta
    assert d[2] < -0.0005 and d[0] > 0.00015  # backs off, slides along +x
    assert np.linalg.norm(d[:3]) <= ControlGains().max_offset_m + 1e-12
    for _ in range(500):  # the excess force is gone: the offset drifts back to the plan (1 s)
        ctl.tick(0.008, pose, np.array([0.0, 0.0, -2.0, 0, 0, 0]))
    assert np.linalg.norm(ctl.delta[:3]) < 0.02 * np.linalg.norm(d[:3])


def test_the_seat_push_holds_the_admittance():
    """The seat presses the peg home: the force it builds must not back the target off (it did:
    the target then travelled 2-3 mm past the bottom to reach the seat force)."""
    ctl = controller()
    pose = ctl.start_tcp2base()
    for _ in range(50):
        ctl.tick(0.008, pose, np.array([0.0, 0.0, -6.0, 0, 0, 0]))
    held = ctl.delta.copy()
    assert np.linalg.norm(held[:3]) > 0.0005
    for _ in range(50):  # 8 N against the bottom while seating: the offset stays where it was
        ctl.tick(0.008, pose, np.array([0.0, 0.0, -8.0, 0, 0, 0]), hold_admittance=True)
    assert np.array_equal(ctl.delta, held)
    ctl.tick(0.008, pose, np.array([0.0, 0.0, -8.0, 0, 0, 0]))
    assert ctl.delta[2] < held[2]  # without the hold it backs off further


def test_learning_adds_the_correction_to_the_next_run():
    ctl = controller()
    pose = ctl.start_tcp2base()
    for _ in range(100):
        ctl.tick(0.008, pose, np.array([2.0, 0.0, 0.0, 0, 0, 0]))
    nxt = ctl.learned_next(0.5, smooth_s=0.0)
    s = ctl.records[-1].s
    assert np.allclose(nxt.at(s)[:3], 0.5 * ctl.delta[:3], atol=2e-5)
    again = DmpController(ctl.dmp, np.eye(4), ctl.reference_t_s, ctl.reference_wrench, nxt, ctl.gains)
    shifted = again.plan_in_hole(s, ctl.state)  # the same DMP state, the learned offset added
    assert np.allclose(shifted[:3, 3] - ctl.plan_in_hole(s, ctl.state)[:3, 3], nxt.at(s)[:3])


def test_offset_table_interpolates_and_holds_the_ends():
    table = OffsetTable(0.1, np.array([[0.0] * 6, [1.0] * 6, [3.0] * 6]))
    assert np.allclose(table.at(0.05), 0.5) and np.allclose(table.at(0.15), 2.0)
    assert np.allclose(table.at(-1.0), 0.0) and np.allclose(table.at(9.0), 3.0)


def test_past_the_demonstrations_end_the_plan_holds_the_goal():
    ctl = controller()
    pose = ctl.start_tcp2base()
    while not ctl.finished():  # the TCP follows the target: no tracking error, no phase stopping
        pose, _ = ctl.tick(0.05, pose, np.zeros(6))
    at_end = ctl.plan_in_hole(ctl.state.s)
    for _ in range(100):  # 5 s past the end (the seat phase runs there)
        pose, ff = ctl.tick(0.05, pose, np.zeros(6))
    assert ctl.state.s > ctl.duration_s + 4.9
    assert np.allclose(ctl.plan_in_hole(ctl.state.s), at_end) and np.allclose(pose, at_end) and not ff.any()
    assert np.linalg.norm(at_end[:3, 3] - ctl.dmp.goal_position) < 1e-4
