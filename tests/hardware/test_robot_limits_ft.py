"""Sim robot: F/T behaviour, command refusal, protective stop, compliant-mount sag."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.errors import LimitViolation
from hardware.interface import MotionStatus
from hardware.sim.tool import MOUNT_JOINTS
from tests.hardware.helpers import at_port, move

pytestmark = pytest.mark.sim
G = 9.81


def tool_mass_kg(cell) -> float:
    small_links_kg = 0.005 * (len(MOUNT_JOINTS) - 1)
    return cell.config.ft.sensor_mass_kg + cell.config.plug.mass_kg + small_links_kg


def test_ft_near_zero_after_zeroing_in_free_motion(cell) -> None:
    cell.run(0.2)
    cell.robot.zero_ft()
    start = cell.robot.state().tcp2base
    goal = start.copy()
    goal[:3, 3] += [0.0, -0.05, 0.03]
    cell.robot.move_linear(goal, 0.05, 0.5)
    forces = []
    while cell.robot.state().motion is MotionStatus.MOVING:
        cell.step(0.008)
        forces.append(np.linalg.norm(cell.robot.state().wrench_tcp[:3]))
    assert len(forces) > 50
    assert np.mean(forces) < 0.5
    assert np.max(forces) < 1.2


def test_ft_reflects_plug_gravity_when_rotated_without_zeroing(cell) -> None:
    cell.run(0.2)
    cell.robot.zero_ft()
    before = cell.robot.state().wrench_tcp.copy()
    q = cell.robot.state().q_rad.copy()
    q[5] += np.pi / 2  # turn the tool 90 deg about its (horizontal) axis
    cell.robot.move_joints(q, 0.8, 2.0)
    cell.run_until_settled()
    cell.run(0.3)
    after = cell.robot.state().wrench_tcp
    weight = tool_mass_kg(cell) * G
    # the weight moved from one lateral TCP axis to the other: |dF| = sqrt(2) m g
    assert np.linalg.norm(after[:3] - before[:3]) == pytest.approx(np.sqrt(2) * weight, rel=0.05)
    assert abs(after[2]) < 0.6  # still horizontal: nothing along the tool axis
    q[5] -= np.pi / 2
    cell.robot.move_joints(q, 0.8, 2.0)
    cell.run_until_settled()


def test_mount_sags_by_weight_over_lateral_stiffness(cell) -> None:
    # the tool points along +x, TCP y is down: gravity deflects the lateral spring by m g / k
    cell.run(0.3)
    sag = cell.truth().mount_deflection[1]
    distal_kg = cell.config.plug.mass_kg + 0.01
    assert sag == pytest.approx(distal_kg * G / cell.config.mount.lateral_stiffness_npm, rel=0.03)


def test_move_outside_workspace_is_refused_and_nothing_moves(cell) -> None:
    q0 = cell.robot.state().q_rad.copy()
    goal = cell.robot.state().tcp2base.copy()
    goal[2, 3] = 1.42
    with pytest.raises(LimitViolation, match=r"target z=1\.420 m is outside the workspace box "
                                             r"z in \[-0\.050, 1\.000\] m"):
        cell.robot.move_linear(goal, 0.05, 0.5)
    with pytest.raises(LimitViolation, match="max_tcp_speed_mps"):
        cell.robot.move_linear(cell.robot.state().tcp2base, 1.0, 0.5)
    cell.run(0.1)
    assert np.max(np.abs(cell.robot.state().q_rad - q0)) < 1e-5
    assert cell.robot.state().motion is not MotionStatus.MOVING


def test_push_into_housing_triggers_protective_stop(cell) -> None:
    # the tip 40 mm right of the socket is in front of the housing face (clear of the cover)
    move(cell, at_port(cell, 0.04, 0.0, -0.03), 0.1)
    cell.run(0.2)
    cell.robot.zero_ft()
    cell.robot.move_linear(at_port(cell, 0.04, 0.0, 0.015), 0.02, 0.5)  # 15 mm into the face
    cell.run_until_settled(timeout_s=5.0)
    st = cell.robot.state()
    assert st.motion is MotionStatus.PROTECTIVE_STOP
    assert st.protective_stop
    reason = cell.robot.engine.stop_reason
    assert reason.startswith("measured force |F|=") and "exceeds max_force_n=150.0 N" in reason
    assert float(reason.split("=")[1].split()[0]) > cell.limits.max_force_n
    assert np.linalg.norm(st.wrench_tcp[:3]) > cell.limits.max_force_n * 0.8  # still pressing
    q_stop = st.q_rad.copy()
    cell.run(0.3)
    assert np.max(np.abs(cell.robot.state().q_rad - q_stop)) < 1e-4  # motion stopped
    with pytest.raises(LimitViolation, match="protective stop"):
        cell.robot.move_linear(at_port(cell, 0.04, 0.0, -0.03), 0.05, 0.5)
    cell.robot.reset_protective_stop()
    status, _ = move(cell, at_port(cell, 0.04, 0.0, -0.03), 0.05)
    assert status is MotionStatus.DONE
    assert not cell.robot.state().protective_stop


def test_stop_during_a_move_brakes_and_reports_stopped(cell) -> None:
    start = cell.robot.state().tcp2base
    goal = start.copy()
    goal[2, 3] += 0.08
    cell.robot.move_linear(goal, 0.1, 1.0)
    cell.run(0.3)
    assert cell.robot.state().motion is MotionStatus.MOVING
    cell.robot.stop(1.0)
    assert cell.run_until_settled(2.0) is MotionStatus.STOPPED
    cell.run(0.2)
    st = cell.robot.state()
    assert start[2, 3] + 0.01 < st.tcp2base[2, 3] < goal[2, 3] - 0.01
    assert np.linalg.norm(st.tcp_twist_base[:3]) < 1e-3
