"""Faults over real sockets, one emulator for the module: each ends with the arm stopped, a
clear fault, and no hang (every test is time-bounded; every wait has a timeout)."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from hardware.interface import MotionStatus, SafetyLimits, StopCause
from hardware.ur.robot import UrRobot
from hardware.ur.rtde_client import RtdeClient
from tests.ur.conftest import TEST_HZ, EmulatorProcess, driver_config, start_emulator, wait_motion, wait_until

pytestmark = [pytest.mark.sim, pytest.mark.realtime]


@pytest.fixture(scope="module")
def emu():
    e = start_emulator("--frequency", TEST_HZ)
    yield e
    e.stop()


@pytest.fixture
def robot(emu: EmulatorProcess, request: pytest.FixtureRequest):
    wait_until(lambda: not emu.status()["running"], 5, "the previous control script to end")
    # the driver's own watchdogs (3 missed periods) where they are under test; elsewhere the
    # shared-machine tolerance, so that a loaded CI machine's scheduling is not the fault seen
    strict = "stall" in request.node.name
    r = UrRobot(driver_config(emu, strict=strict), SafetyLimits())
    r.connect()
    yield r
    r.close()


def arm_speed(emu: EmulatorProcess) -> float:
    """|qd| max, read by an independent RTDE client."""
    c = RtdeClient(emu.host, emu.ports["rtde"])
    c.connect()
    c.setup_outputs(["actual_qd", "runtime_state"], 125)
    c.start()
    values = c.receive(1.0)
    c.close()
    return float(np.max(np.abs(values["actual_qd"])))


def start_slow_move(robot: UrRobot) -> None:
    q = robot.state().q_rad
    # toward the middle of the base joint's range: the tests of this module share one emulator,
    # and each stops its move part way, so always turning the same way walked joint 0 to its limit
    target = q + np.array([-0.4 if q[0] > 0 else 0.4, 0, 0, 0, 0, 0])
    robot.move_joints(target, 0.1, 0.5)
    wait_until(lambda: np.max(np.abs(robot.state().qd_radps)) > 0.05, 15, "the arm to move")  # slow on a loaded machine


def assert_stopped(emu: EmulatorProcess) -> None:
    wait_until(lambda: arm_speed(emu) < 1e-3, 5, "the arm to stand still")
    # the control script ended: nothing commands the arm (it may end a few cycles after the
    # arm stood still on a loaded machine)
    wait_until(lambda: not emu.status()["running"], 5, "the control script to end")


def test_rtde_stall_is_a_fault_within_a_few_periods(emu: EmulatorProcess, robot: UrRobot):
    start_slow_move(robot)
    t0 = time.monotonic()
    emu.fault("stall")
    wait_until(lambda: robot.fault is not None, 3, "the fault")
    took = time.monotonic() - t0
    assert "no state from the controller" in robot.fault and "more than 3 missing periods" in robot.fault
    assert robot.state().stop_cause is StopCause.FAULT
    emu.fault("resume")
    assert_stopped(emu)
    assert took < 1.0


def test_a_malformed_rtde_package_is_a_fault(emu: EmulatorProcess, robot: UrRobot):
    start_slow_move(robot)
    emu.fault("corrupt")
    wait_until(lambda: robot.fault is not None, 3, "the fault")
    assert "malformed" in robot.fault
    assert_stopped(emu)


def test_a_dropped_rtde_socket_mid_move(emu: EmulatorProcess, robot: UrRobot):
    start_slow_move(robot)
    emu.fault("drop", which="rtde")
    wait_until(lambda: robot.fault is not None, 3, "the fault")
    assert "RTDE" in robot.fault and "closed" in robot.fault
    assert_stopped(emu)


def test_a_dropped_command_socket_mid_move_brakes_the_arm(emu: EmulatorProcess, robot: UrRobot):
    start_slow_move(robot)
    emu.fault("drop", which="reverse")
    wait_until(lambda: robot.fault is not None, 3, "the fault")
    assert "control script stopped" in robot.fault or "command channel" in robot.fault
    assert_stopped(emu)
    assert "braking" in emu.log()


def test_the_pc_going_silent_is_braked_by_the_robot(emu: EmulatorProcess, robot: UrRobot):
    start_slow_move(robot)
    link = robot.session.link
    assert link is not None
    os.kill(link._proc.pid, signal.SIGSTOP)  # the PC stops sending, nothing tells the robot
    try:
        assert_stopped(emu)  # the control script's 20 ms receive timeout braked the arm by itself
        assert "no command within the receive timeout" in emu.log()
    finally:
        os.kill(link._proc.pid, signal.SIGCONT)
    wait_until(lambda: robot.fault is not None, 5, "the fault")


def test_emergency_stop_is_a_fault(emu: EmulatorProcess, robot: UrRobot):
    start_slow_move(robot)
    emu.fault("estop")
    wait_until(lambda: robot.fault is not None, 3, "the fault")
    assert "emergency stop" in robot.fault
    assert robot.state().motion is MotionStatus.STOPPED
    assert_stopped(emu)
    emu.fault("estop_release")
    from hardware.ur.dashboard import DashboardClient

    d = DashboardClient(emu.host, emu.ports["dashboard"])
    d.connect()
    assert d.power_on() == "Powering on" and d.brake_release() == "Brake releasing"
    d.close()


def test_protective_stop_recovery_after_5_s(emu: EmulatorProcess, robot: UrRobot):
    start_slow_move(robot)
    emu.fault("protective_stop")
    wait_until(lambda: robot.state().motion is MotionStatus.PROTECTIVE_STOP, 3, "the protective stop")
    s = robot.state()
    assert s.protective_stop and s.stop_cause is StopCause.PROTECTIVE_STOP and robot.fault is None
    t0 = time.monotonic()
    robot.reset_protective_stop()
    back = robot.state().tcp2base.copy()
    back[2, 3] += 0.02
    robot.move_linear(back, 0.05, 0.5)  # held until the arm accepts commands again
    assert robot.state().motion is MotionStatus.MOVING
    s = wait_motion(robot, 15)
    assert s.motion is MotionStatus.DONE and not s.protective_stop and robot.fault is None
    assert time.monotonic() - t0 >= 4.9  # UR's 5 s rule, honoured
    texts = [t for _, t in robot.events]
    assert any("unlock protective stop -> Protective stop releasing" in t for t in texts)
    assert any("protective stop recovered" in t for t in texts)
