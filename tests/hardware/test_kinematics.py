"""Pinocchio UR5 kinematics: IK round trip, Jacobian, agreement with PyBullet's link poses."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from hardware.assets import ur5_urdf_for_pybullet, ur5_urdf_path
from hardware.errors import HardwareError, UnreachableError
from hardware.kinematics import Ur5Kinematics
from hardware.mock import DEFAULT_HOME_Q_RAD
from hardware.transforms import pose_error, pose_from_pos_quat, translation

HOME = np.array(DEFAULT_HOME_Q_RAD)


@pytest.fixture(scope="module")
def kin() -> Ur5Kinematics:
    return Ur5Kinematics(translation(z_m=0.2))


def test_urdf_copy_has_absolute_mesh_paths() -> None:
    text = ur5_urdf_for_pybullet().read_text()
    assert "package://" not in text
    assert ur5_urdf_path().is_file()


def test_fk_ik_round_trip_random_reachable_poses(kin: Ur5Kinematics) -> None:
    rng = np.random.default_rng(7)
    worst_pos, worst_rot = 0.0, 0.0
    for _ in range(60):
        q_true = HOME + rng.uniform(-0.6, 0.6, 6)
        target = kin.tcp2base(q_true)
        seed = q_true + rng.uniform(-0.15, 0.15, 6)
        q = kin.ik(target, seed).q_rad
        err_pos, err_rot = pose_error(kin.tcp2base(q), target)
        worst_pos, worst_rot = max(worst_pos, err_pos), max(worst_rot, err_rot)
    assert worst_pos < 1e-6, worst_pos
    assert worst_rot < 1e-6, worst_rot


def test_ik_stays_on_seed_branch(kin: Ur5Kinematics) -> None:
    target = kin.tcp2base(HOME)
    target[:3, 3] += [0.03, -0.02, 0.01]
    q = kin.ik(target, HOME).q_rad
    assert np.max(np.abs(q - HOME)) < 0.2


def test_ik_unreachable_raises_clear_error(kin: Ur5Kinematics) -> None:
    target = kin.tcp2base(HOME)
    target[:3, 3] = [2.0, 0.0, 0.5]
    with pytest.raises(UnreachableError, match=r"expected an IK solution .* \[2.0, 0.0, 0.5\]"):
        kin.ik(target, HOME)
    assert issubclass(UnreachableError, HardwareError)


def test_ik_near_finds_the_seeded_solution_and_falls_back_on_a_far_guess(kin: Ur5Kinematics) -> None:
    """The path check's solver: from a guess a few mm / degrees away the same joints as
    ``ik`` (same branch), from a far guess still the seeded branch's (the damped fallback),
    and an unreachable pose is ``ik``'s clear error."""
    rng = np.random.default_rng(11)
    for spread in (0.01, 0.05, 0.4):  # near (Newton) ... far (the fallback)
        for _ in range(20):
            q_true = HOME + rng.uniform(-0.6, 0.6, 6)
            target = kin.tcp2base(q_true)
            guess = q_true + rng.uniform(-spread, spread, 6)
            q = kin.ik_near(target, guess)
            err_pos, err_rot = pose_error(kin.tcp2base(q), target)
            assert err_pos < 1e-6 and err_rot < 1e-6, (spread, err_pos, err_rot)
            np.testing.assert_allclose(q, kin.ik(target, guess).q_rad, atol=1e-4)  # the same branch (1e-7 vs 1e-9)
            assert np.all(q >= kin.q_min_rad) and np.all(q <= kin.q_max_rad)
    target = kin.tcp2base(HOME)
    target[:3, 3] = [2.0, 0.0, 0.5]
    with pytest.raises(UnreachableError, match=r"\[2.0, 0.0, 0.5\]"):
        kin.ik_near(target, HOME)


def test_jacobian_matches_finite_differences(kin: Ur5Kinematics) -> None:
    q = HOME + 0.1
    jac = kin.jacobian_tcp(q)
    eps = 1e-7
    t0 = kin.tcp2base(q)
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = eps
        t1 = kin.tcp2base(q + dq)
        v = (t1[:3, 3] - t0[:3, 3]) / eps
        skew_w = (t1[:3, :3] @ t0[:3, :3].T - np.eye(3)) / eps
        w = np.array([skew_w[2, 1], skew_w[0, 2], skew_w[1, 0]])
        np.testing.assert_allclose(jac[:3, i], v, atol=1e-5)
        np.testing.assert_allclose(jac[3:, i], w, atol=1e-5)


def test_pinocchio_fk_agrees_with_pybullet_links(kin: Ur5Kinematics) -> None:
    cid = p.connect(p.DIRECT)
    try:
        # PyBullet world == UR ``base`` frame: the URDF root is turned 180 deg about z.
        robot = p.loadURDF(str(ur5_urdf_for_pybullet()), useFixedBase=True,
                           baseOrientation=[0, 0, 1, 0], physicsClientId=cid)
        names = {p.getJointInfo(robot, j, physicsClientId=cid)[12].decode(): j
                 for j in range(p.getNumJoints(robot, physicsClientId=cid))}
        rng = np.random.default_rng(3)
        for _ in range(10):
            q = HOME + rng.uniform(-1.0, 1.0, 6)
            for i in range(6):
                p.resetJointState(robot, i + 1, q[i], physicsClientId=cid)
            for link in ("upper_arm_link", "forearm_link", "wrist_2_link", "wrist_3_link",
                         "tool0", "base"):
                st = p.getLinkState(robot, names[link], computeForwardKinematics=True,
                                    physicsClientId=cid)
                pb_pose = pose_from_pos_quat(st[4], st[5])
                err_pos, err_rot = pose_error(kin.link2base(q, link), pb_pose)
                assert err_pos < 1e-6 and err_rot < 1e-6, (link, err_pos, err_rot)
    finally:
        p.disconnect(cid)


def test_the_dh_builder_reproduces_the_ur5_urdf() -> None:
    """UR's DH table for the UR5 and example-robot-data's URDF agree to 1e-9 m: the builder that
    makes the UR5e (no URDF ships) is right."""
    import pinocchio as pin

    from hardware.kinematics import UR_DH, model_from_dh

    model = model_from_dh(UR_DH["ur5"], 3.15, (150.0,) * 6)
    data = model.createData()
    urdf = Ur5Kinematics()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-3.0, 3.0, 6)
        pin.framesForwardKinematics(model, data, q)
        assert np.abs(data.oMf[model.getFrameId("tool0")].homogeneous - urdf.flange2base(q)).max() < 1e-9


def test_ur5e_model_matches_universal_robots_figures() -> None:
    """At zero joints a UR5e's tool flange is at (a2 + a3, -(d4 + d6), d1 - d5) = (-817.2,
    -232.9, 62.8) mm in base (UR's DH table); IK round trips; the view's URDF has the same chain."""
    import pinocchio as pin

    from hardware.kinematics import dh_urdf

    k = Ur5Kinematics(translation(z_m=0.2), robot_model="ur5e")
    assert np.allclose(k.flange2base(np.zeros(6))[:3, 3], [-0.8172, -0.2329, 0.0628], atol=1e-9)
    assert not np.allclose(k.flange2base(HOME), Ur5Kinematics().flange2base(HOME), atol=0.005)
    target = k.tcp2base(HOME + 0.1)
    sol = k.ik(target, HOME)
    assert pose_error(k.tcp2base(sol.q_rad), target)[0] < 1e-6
    view = pin.buildModelFromUrdf(str(dh_urdf("ur5e")))
    data = view.createData()
    q = HOME + 0.3
    pin.framesForwardKinematics(view, data, q)
    assert np.abs(data.oMf[view.getFrameId("tool0")].homogeneous - k.flange2base(q)).max() < 1e-8
    with pytest.raises(ValueError, match="robot_model"):
        Ur5Kinematics(robot_model="ur10")
