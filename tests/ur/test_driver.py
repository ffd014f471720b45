"""The driver against the emulator over real sockets: connect checks, moves, the force guard
at the controller rate, stop, F/T zeroing, command latency."""

from __future__ import annotations

import time

import numpy as np
import pytest

from hardware.errors import HardwareFault, LimitViolation
from hardware.interface import MotionStatus, SafetyLimits, StopCause
from hardware.ur.robot import UrRobot
from tests.ur.conftest import TEST_HZ, driver_config, start_emulator, wait_motion

pytestmark = [pytest.mark.sim, pytest.mark.realtime]


@pytest.fixture(scope="module")
def robot():
    """One emulator and one connected driver for the motion tests of this module (each test
    moves relative to where the last one left the arm)."""
    emu = start_emulator("--frequency", TEST_HZ)
    r = UrRobot(driver_config(emu), SafetyLimits())
    try:
        r.connect()
        yield r
    finally:
        r.close()
        emu.stop()


@pytest.mark.parametrize(("args", "words"), [
    (("--start-state", "power_off"), ["not powered", "power it on", "brakes are not released"]),
    (("--local-control",), ["local control", "Remote Control"]),
])
def test_connect_says_exactly_what_is_missing(args: tuple[str, ...], words: list[str]):
    emu = start_emulator(*args)
    try:
        robot = UrRobot(driver_config(emu), SafetyLimits())
        with pytest.raises(HardwareFault) as err:
            robot.connect()
        text = str(err.value)
        assert "not ready" in text and all(w in text for w in words), text
    finally:
        emu.stop()


def test_the_wrong_arm_model_is_refused_at_connect_naming_the_one_that_fits():
    """The emulator is a UR5: a driver set up for a UR5e does not move and says to set ur5."""
    emu = start_emulator("--frequency", TEST_HZ)
    try:
        robot = UrRobot(driver_config(emu, robot_model="ur5e"), SafetyLimits())
        with pytest.raises(HardwareFault) as err:
            robot.connect()
        text = str(err.value)
        assert "UR5E model puts the TCP" in text and "robot_model: ur5" in text, text
        robot.close()
    finally:
        emu.stop()


def test_moves_reach_their_targets_and_report_done(robot: UrRobot):
    s0 = robot.state()
    q = s0.q_rad + np.array([0.08, 0, 0, 0, 0, 0])
    robot.move_joints(q, 0.1, 1.0)
    assert robot.state().motion is MotionStatus.MOVING
    s = wait_motion(robot)
    assert s.motion is MotionStatus.DONE and np.abs(s.q_rad - q).max() < 2e-3
    target = s.tcp2base.copy()
    target[2, 3] -= 0.04
    robot.move_linear(target, 0.05, 0.5)
    s = wait_motion(robot)
    assert s.motion is MotionStatus.DONE
    assert np.linalg.norm(s.tcp2base[:3, 3] - target[:3, 3]) < 1e-3


def test_limits_are_checked_before_anything_is_sent(robot: UrRobot):
    target = robot.state().tcp2base.copy()
    target[0, 3] = 2.0  # outside the workspace
    with pytest.raises(LimitViolation, match="workspace"):
        robot.move_linear(target, 0.05, 0.5)
    with pytest.raises(LimitViolation, match="max_tcp_speed_mps"):
        robot.move_velocity(np.array([1.0, 0, 0, 0, 0, 0]), 0.5)
    assert robot.state().motion is not MotionStatus.MOVING


def test_the_force_guard_stops_a_move_on_contact(robot: UrRobot):
    down = robot.state().tcp2base.copy()
    down[2, 3] = 0.45  # level with the cover
    robot.move_linear(down, 0.1, 0.5)
    assert wait_motion(robot).motion is MotionStatus.DONE
    robot.zero_ft()
    assert np.linalg.norm(robot.state().wrench_tcp[:3]) < 1.0  # tared at once
    forward = robot.state().tcp2base.copy()
    forward[0, 3] = 0.76  # through the cover: only the guard ends this move
    robot.move_linear(forward, 0.04, 0.5, stop_on_force_n=5.0)
    s = wait_motion(robot, 15)
    assert s.motion is MotionStatus.STOPPED and s.stop_cause is StopCause.FORCE_GUARD, s.stop_reason
    assert "force guard" in s.stop_reason
    assert 0.68 < s.tcp2base[0, 3] < 0.73  # stopped at the cover, far short of the target
    assert float(np.linalg.norm(s.wrench_tcp[:3])) < 60  # braked promptly, no crushing


def test_stop_ends_a_velocity_motion(robot: UrRobot):
    robot.move_velocity(np.array([0.0, 0.0, 0.03, 0, 0, 0]), 0.5)
    time.sleep(0.4)
    z0 = robot.state().tcp2base[2, 3]
    robot.stop()
    s = wait_motion(robot)
    assert s.motion is MotionStatus.STOPPED and s.stop_cause is StopCause.COMMANDED
    assert s.tcp2base[2, 3] > z0 - 1e-3 and np.linalg.norm(s.tcp_twist_base[:3]) < 0.005


def test_commands_reach_the_arm_within_a_few_control_periods(robot: UrRobot):
    period = 1.0 / float(TEST_HZ)
    robot.ack_latencies_s.clear()
    for _ in range(10):
        robot.zero_ft()
        time.sleep(0.05)
    lat = sorted(robot.ack_latencies_s)
    assert len(lat) >= 8
    # queued -> next RTDE package -> script reads it in its next cycle -> ack in the package after:
    # 2 periods nominal; the median must stay well within 5 periods on a loaded machine
    assert lat[len(lat) // 2] < 5 * period, [round(v / period, 2) for v in lat]


def test_joint_streaming_follows_the_setpoints(robot: UrRobot):
    period = 1.0 / float(TEST_HZ)
    q0 = robot.state().q_rad.copy()
    steps = 60
    for k in range(1, steps + 1):  # 0.06 rad of wrist 3 in 60 setpoints, one per control period
        robot.servo_joints(q0 + np.array([0, 0, 0, 0, 0, 0.001 * k]), lookahead_s=0.05, gain=300)
        time.sleep(period)
    time.sleep(0.4)
    q = robot.state().q_rad
    assert abs(q[5] - (q0[5] + 0.06)) < 0.01 and np.abs(q[:5] - q0[:5]).max() < 2e-3
    robot.stop()
    assert wait_motion(robot).motion is MotionStatus.STOPPED
    with pytest.raises(LimitViolation, match="joint"):
        robot.servo_joints(q + np.array([0, 0, 0, 0, 0, 0.5]))  # a jump: refused


def test_force_mode_freedrive_and_payload_are_served(robot: UrRobot):
    from hardware.ur import frames as fr

    seq_before = robot._seq
    robot.set_payload(1.1, (0.0, 0.0, 0.08))
    robot.zero_ft()  # at rest, before force mode (else the tool's weight drives it down)
    time.sleep(0.1)
    robot.force_mode(np.eye(4), [0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 0, 0], 2, [0.1, 0.1, 0.02, 0.5, 0.5, 0.5])
    time.sleep(0.3)
    z0 = robot.state().tcp2base[2, 3]
    time.sleep(0.3)
    assert abs(robot.state().tcp2base[2, 3] - z0) < 2e-3  # compliant along z, nothing pushes: it stays
    robot.end_force_mode()
    robot.freedrive(True)
    robot.freedrive(False)
    time.sleep(0.2)
    assert robot._last is not None and robot._last.ack_seq >= seq_before + 6
    assert robot.fault is None
    with pytest.raises(LimitViolation):
        robot.force_mode(np.eye(4), [0, 0, 1, 0, 0, 0], [0, 0, -500, 0, 0, 0], 2, [0.1] * 6)
    assert fr.Mode.FORCE_MODE in fr.FORMS


def test_a_script_that_does_not_compile_is_refused(robot: UrRobot):
    """Sent to a second controller-like port: a compile error is logged, no program starts (the
    running control script is not preempted by a program that does not compile)."""
    from hardware.ur.secondary import send_script

    session = robot.session
    send_script(session.ip, robot.config.secondary_port, "def broken():\n  movej([1, 2\nend\n")
    time.sleep(0.3)
    assert robot.fault is None and robot.state().fault is None  # still running: ours was not replaced
    messages = [text for _, text in session.messages.messages] if session.messages else []
    assert any("compile error: line 2" in m and "program not started" in m for m in messages), messages
