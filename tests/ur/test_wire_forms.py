"""Nothing from a mission reaches the controller as text: the control script is a fixed
template filled with checked numbers, and every driver call either refuses its input or puts
frames of the fixed forms on the wire (hypothesis feeds arbitrary strings and numbers)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hardware.errors import ConfigError, HardwareError
from hardware.interface import SafetyLimits
from hardware.transforms import pose_from_pos_rotvec
from hardware.ur import frames as fr
from hardware.ur.config import UrConfig
from hardware.ur.link import Sample
from hardware.ur.poses import pose_vector
from hardware.ur.robot import UrRobot
from hardware.ur.script import render, template

HOME_Q = np.array([3.404, -2.1074, 2.2328, -3.267, -1.8332, 0.0])

anything = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12), st.text(max_size=20),
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), max_size=8), st.none(), st.booleans())
number = st.floats(allow_nan=True, allow_infinity=True, min_value=None, max_value=None)
small = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False)


def offline_robot() -> UrRobot:
    """A driver that has one state from a (pretend) controller and never connects."""
    robot = UrRobot(UrConfig(host="192.0.2.1"), SafetyLimits())
    tcp = robot.kinematics.tcp2base(HOME_Q)
    z6 = np.zeros(6)
    robot._last = Sample(1.0, 0.0, HOME_Q.copy(), z6, HOME_Q.copy(), np.array(pose_vector(tcp)), z6, z6, None,
                         7, 1, 1, 2, 3, 0, 0, 0, 0.0)
    return robot


def wire(robot: UrRobot) -> list[fr.Frame]:
    """Every frame the driver queued, decoded (raises if one is not a fixed form)."""
    return [fr.decode(frame) for _, frame, _ in robot._queue]


def call(robot: UrRobot, name: str, *args: Any) -> None:
    try:
        getattr(robot, name)(*args)
    except (HardwareError, TypeError, ValueError, IndexError):
        pass  # refused: the point is what reached the wire


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(["move_linear", "move_joints", "move_velocity", "stop", "zero_ft",
                                           "servo_joints", "force_mode", "freedrive", "set_payload",
                                           "end_force_mode", "reset_protective_stop"]),
                          st.lists(anything, min_size=0, max_size=5)), min_size=1, max_size=6))
def test_arbitrary_input_never_leaves_the_fixed_forms(calls: list[tuple[str, list[Any]]]):
    robot = offline_robot()
    for name, args in calls:
        call(robot, name, *args)
    for frame in wire(robot):
        assert frame.mode in fr.FORMS
        assert all(math.isfinite(v) for v in frame.params)
        assert frame.timeout_ms == robot.config.receive_timeout_ms


@settings(max_examples=60, deadline=None)
@given(st.tuples(small, small, small), st.tuples(small, small, small), number, number, st.one_of(st.none(), number))
def test_linear_moves_on_the_wire_are_within_the_limits(pos: Any, rot: Any, speed: float, accel: float,
                                                        guard: float | None):
    robot = offline_robot()
    target = pose_from_pos_rotvec(np.asarray(pos) * 0.2 + [0.45, 0.15, 0.5], np.asarray(rot) * 0.1 + [1.2, 1.2, 1.2])
    call(robot, "move_linear", target, speed, accel, guard)
    for frame in wire(robot):
        assert frame.mode is fr.Mode.MOVEL
        lim = robot.limits
        assert 0 < frame.params[7] <= lim.max_tcp_speed_mps and 0 < frame.params[6] <= lim.max_tcp_accel_mps2
        assert all(lo <= p <= hi for p, lo, hi in zip(frame.params[:3], lim.workspace_min_m, lim.workspace_max_m,
                                                       strict=True))
        assert 0 <= frame.params[8] < lim.max_force_n


def test_a_valid_move_becomes_exactly_one_frame_of_its_form():
    robot = offline_robot()
    robot.move_joints(HOME_Q + 0.05, 0.1, 1.0)
    (frame,) = wire(robot)
    assert frame.mode is fr.Mode.MOVEJ and np.allclose(frame.params[:6], HOME_Q + 0.05, atol=1e-6)
    assert frame.params[6:] == (1.0, 0.1)


@pytest.mark.parametrize("bad", ["1.2.3.4; popup(\"x\")", "localhost", "", "10.0.0.1\nhalt", "256.1.1.1"])
def test_the_script_takes_only_an_ipv4_address(bad: str):
    with pytest.raises(ConfigError):
        render(bad, 50002)


def test_the_script_is_the_template_with_numbers_only():
    text = render("10.1.2.3", 50002, 5.0)
    parts = template().split("{{")
    assert text.startswith(parts[0])
    for chunk in parts[1:]:
        rest = chunk.split("}}", 1)[1]
        assert rest[:40] in text  # every fixed piece of the template is there, unchanged
    for line_t, line_r in zip(template().splitlines(), text.splitlines(), strict=True):
        if line_t != line_r:  # a substituted line differs only by digits and dots
            diff = set(line_r) - set(line_t.replace("{{", "").replace("}}", ""))
            assert diff <= set("0123456789.")


def test_a_motion_held_during_protective_stop_recovery_is_dropped_by_stop():
    from hardware.interface import MotionStatus

    robot = offline_robot()
    robot._controller_ps, robot._reset_requested = True, True
    robot.move_joints(HOME_Q + 0.05, 0.1, 1.0)
    assert robot.state().motion is MotionStatus.MOVING and robot._deferred is not None and not robot._queue
    robot.stop()
    assert robot.state().motion is MotionStatus.PROTECTIVE_STOP and robot._deferred is None
    robot._reset_requested = False
    with pytest.raises(HardwareError, match="reset_protective_stop"):
        robot.move_joints(HOME_Q, 0.1, 1.0)  # latched and no recovery asked: refused, nothing sent
    assert not robot._queue
