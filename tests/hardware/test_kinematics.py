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
