"""Kinematic mock robot and the shared motion engine / trajectory generators."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.errors import LimitViolation
from hardware.interface import MotionStatus, SafetyLimits
from hardware.mock import DEFAULT_HOME_Q_RAD, MockRobot, VirtualWall
from hardware.trajectory import Brake, Trapezoid
from hardware.transforms import pose_error

DT = 0.008


def run(robot: MockRobot, max_s: float) -> list[np.ndarray]:
    traj = []
    for _ in range(int(max_s / DT)):
        robot.step(DT)
        traj.append(robot.state().tcp2base[:3, 3].copy())
        if robot.state().motion is not MotionStatus.MOVING:
            break
    return traj


def test_trapezoid_profile_reaches_distance_with_bounded_speed() -> None:
    prof = Trapezoid(0.1, 0.05, 0.5)
    ts = np.linspace(0, prof.duration_s, 500)
    pos, vel = zip(*(prof.sample(t) for t in ts), strict=True)
    assert prof.sample(prof.duration_s + 1)[0] == pytest.approx(0.1)
    assert max(vel) <= 0.05 + 1e-12
    assert np.all(np.diff(pos) >= -1e-15)
    tri = Trapezoid(0.001, 0.05, 0.5)  # too short to reach full speed
    assert max(tri.sample(t)[1] for t in np.linspace(0, tri.duration_s, 100)) < 0.05
    brake = Brake(0.2, 0.1, 1.0)
    assert brake.sample(1.0) == pytest.approx((0.2 + 0.005, 0.0))


def test_linear_move_reaches_target_on_a_straight_line() -> None:
    robot = MockRobot()
    start = robot.state().tcp2base
    goal = start.copy()
    goal[:3, 3] += [0.05, -0.03, 0.02]
    robot.move_linear(goal, 0.1, 0.5)
    assert robot.state().motion is MotionStatus.MOVING
    traj = np.array(run(robot, 3.0))
    assert robot.state().motion is MotionStatus.DONE
    assert pose_error(robot.state().tcp2base, goal)[0] < 1e-6
    direction = (goal[:3, 3] - start[:3, 3]) / np.linalg.norm(goal[:3, 3] - start[:3, 3])
    rel = traj - start[:3, 3]
    off_line = rel - np.outer(rel @ direction, direction)
    assert np.max(np.linalg.norm(off_line, axis=1)) < 1e-6
    speeds = np.linalg.norm(np.diff(traj, axis=0), axis=1) / DT
    assert speeds.max() <= 0.1 + 1e-6


def test_guarded_move_stops_at_virtual_wall() -> None:
    robot = MockRobot()
    start = robot.state().tcp2base
    wall_x = start[0, 3] + 0.03
    robot.wall = VirtualWall((wall_x, 0.0, 0.0), (-1.0, 0.0, 0.0), 20000.0)
    goal = start.copy()
    goal[0, 3] += 0.1
    robot.move_linear(goal, 0.02, 0.5, stop_on_force_n=5.0)
    run(robot, 10.0)
    st = robot.state()
    assert st.motion is MotionStatus.STOPPED
    assert st.wrench_tcp[2] < -5.0  # pushing forward: Fz < 0 in the TCP frame
    assert wall_x < st.tcp2base[0, 3] < wall_x + 0.001


def test_wall_push_beyond_force_limit_latches_protective_stop() -> None:
    robot = MockRobot(limits=SafetyLimits(max_force_n=50.0))
    start = robot.state().tcp2base
    robot.wall = VirtualWall((start[0, 3] + 0.01, 0, 0), (-1.0, 0, 0), 20000.0)
    goal = start.copy()
    goal[0, 3] += 0.05
    robot.move_linear(goal, 0.05, 0.5)
    run(robot, 5.0)
    st = robot.state()
    assert st.protective_stop and st.motion is MotionStatus.PROTECTIVE_STOP
    with pytest.raises(LimitViolation, match="protective stop"):
        robot.move_linear(start, 0.05, 0.5)
    robot.reset_protective_stop()
    robot.move_linear(start, 0.05, 0.5)
    assert robot.state().motion is MotionStatus.MOVING


def test_refused_commands_do_not_move() -> None:
    robot = MockRobot()
    q0 = robot.state().q_rad
    goal = robot.state().tcp2base.copy()
    goal[2, 3] = 1.42
    with pytest.raises(LimitViolation, match=r"z=1.420 m is outside the workspace box z in"):
        robot.move_linear(goal, 0.1, 0.5)
    with pytest.raises(LimitViolation, match="exceeds the limit max_tcp_speed_mps"):
        robot.move_linear(robot.state().tcp2base, 5.0, 0.5)
    with pytest.raises(LimitViolation, match="max_joint_speed_radps"):
        robot.move_joints(q0, 10.0, 1.0)
    robot.step(DT)
    np.testing.assert_array_equal(robot.state().q_rad, q0)
    assert robot.state().motion is MotionStatus.IDLE


def test_velocity_motion_ramps_and_stop_decelerates() -> None:
    robot = MockRobot()
    robot.move_velocity(np.array([0.0, 0.0, 0.02, 0, 0, 0]), 0.5)
    for _ in range(50):
        robot.step(DT)
    assert robot.state().tcp_twist_base[2] == pytest.approx(0.02)
    robot.stop(0.5)
    run(robot, 1.0)
    assert robot.state().motion is MotionStatus.STOPPED
    assert np.allclose(robot.state().tcp_twist_base, 0.0)


def test_joint_move_and_zero_ft_with_noise() -> None:
    robot = MockRobot(seed=4, wrench_noise_std=(0.1, 0.005))
    target = np.array(DEFAULT_HOME_Q_RAD) + 0.1
    robot.move_joints(target, 0.1, 1.0)  # faster, every joint moving takes the TCP past 0.25 m/s
    run(robot, 5.0)
    np.testing.assert_allclose(robot.state().q_rad, target, atol=1e-12)
    forces = []
    for _ in range(200):
        robot.step(DT)
        forces.append(robot.state().wrench_tcp[:3])
    assert 0.05 < np.std(forces) < 0.2
    frame = robot.capture()
    assert frame.image_rgb.shape == (480, 640, 3)


def test_velocity_motion_leaving_workspace_latches_protective_stop() -> None:
    tcp = MockRobot().state().tcp2base
    limits = SafetyLimits(workspace_max_m=(0.9, 0.9, float(tcp[2, 3]) + 0.01))
    robot = MockRobot(limits=limits)
    robot.move_velocity(np.array([0.0, 0.0, 0.05, 0, 0, 0]), 0.5)
    run(robot, 2.0)
    st = robot.state()
    assert st.motion is MotionStatus.PROTECTIVE_STOP
    assert "outside the workspace box z" in robot.engine.stop_reason
    assert st.tcp2base[2, 3] <= limits.workspace_max_m[2]


def test_linear_move_slerps_orientation_on_the_geodesic() -> None:
    from scipy.spatial.transform import Rotation

    robot = MockRobot()
    start = robot.state().tcp2base
    goal = start.copy()
    goal[:3, :3] = start[:3, :3] @ Rotation.from_rotvec([0.0, 0.3, 0.2]).as_matrix()
    robot.move_linear(goal, 0.05, 0.5)
    angles = []
    while robot.state().motion is MotionStatus.MOVING:
        robot.step(DT)
        rel = start[:3, :3].T @ robot.state().tcp2base[:3, :3]
        rv = Rotation.from_matrix(rel).as_rotvec()
        if np.linalg.norm(rv) > 1e-3:
            angles.append(rv / np.linalg.norm(rv))
    axis = np.array([0.0, 0.3, 0.2]) / np.linalg.norm([0.0, 0.3, 0.2])
    assert np.max(np.abs(np.array(angles) - axis)) < 1e-6  # one fixed axis: a slerp
    assert pose_error(robot.state().tcp2base, goal)[1] < 1e-6


def test_stop_brakes_along_the_path() -> None:
    robot = MockRobot()
    start = robot.state().tcp2base
    goal = start.copy()
    goal[1, 3] -= 0.1
    robot.move_linear(goal, 0.1, 1.0)
    for _ in range(40):
        robot.step(DT)
    robot.stop(0.5)
    y_at_stop = robot.state().tcp2base[1, 3]
    run(robot, 2.0)
    st = robot.state()
    assert st.motion is MotionStatus.STOPPED
    travelled = y_at_stop - st.tcp2base[1, 3]
    assert travelled == pytest.approx(0.1**2 / (2 * 0.5), abs=0.002)  # v^2 / 2a
    assert abs(st.tcp2base[0, 3] - start[0, 3]) < 1e-9  # still on the line


def test_joint_move_faster_than_the_tcp_speed_limit_is_refused() -> None:
    robot = MockRobot(limits=SafetyLimits(max_tcp_speed_mps=0.05))
    target = np.array(DEFAULT_HOME_Q_RAD)
    target[0] += 0.5
    with pytest.raises(LimitViolation, match=r"the TCP would reach 0\.\d+ m/s, above max_tcp_speed_mps 0\.05"):
        robot.move_joints(target, 1.0, 2.0)
    assert robot.state().motion is MotionStatus.IDLE  # nothing moved
    robot.move_joints(target, 0.05, 1.0)              # slow enough: accepted
