"""Conventions kept across the import boundary. ``perception`` and ``hardware`` import nothing
of ours, so each keeps its own small geometry helpers and ``perception`` its own exit codes:
these tests hold them to the one definition."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from executive.exitcodes import ExitCode
from hardware.transforms import pose_error as hardware_pose_error
from perception.cli import common as perception_cli
from perception.geometry import pose_error as perception_pose_error


def test_perception_commands_use_the_executive_exit_codes():
    assert perception_cli.EXIT_OK == ExitCode.SUCCEEDED
    assert perception_cli.EXIT_FAILED == ExitCode.FAILED
    assert perception_cli.EXIT_INVALID == ExitCode.INVALID_INPUT


def test_both_pose_errors_agree_metres_and_radians_vs_degrees():
    rng = np.random.default_rng(0)
    for _ in range(50):
        a, b = np.eye(4), np.eye(4)
        a[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        b[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * 0.1).as_matrix() @ a[:3, :3]
        a[:3, 3], b[:3, 3] = rng.normal(size=3), rng.normal(size=3)
        m_h, rad = hardware_pose_error(a, b)
        m_p, deg = perception_pose_error(a, b)
        assert math.isclose(m_h, m_p, rel_tol=1e-12) and math.isclose(math.degrees(rad), deg, abs_tol=1e-6)
