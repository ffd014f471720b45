"""tag2base chain, port pose from the tag offset, and the cover tilt definition."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from perception.errors import InvalidInput
from perception.geometry import matrix_from_rotation_translation, matrix_from_rotvec_translation
from perception.tag import cover_tilt, locate_port


def test_locate_port_chain() -> None:
    rng = np.random.default_rng(0)
    tag2camera, camera2flange, flange2base, port2tag = (
        matrix_from_rotvec_translation(Rotation.random(random_state=rng).as_rotvec(), rng.uniform(-0.3, 0.3, 3)) for _ in range(4)
    )
    estimate = locate_port(tag2camera, camera2flange, flange2base, port2tag)
    np.testing.assert_allclose(estimate.tag2base, flange2base @ camera2flange @ tag2camera, atol=1e-12)
    np.testing.assert_allclose(estimate.port2base, flange2base @ camera2flange @ tag2camera @ port2tag, atol=1e-12)
    # the port origin is where the tag frame says it is
    port_origin_in_tag = port2tag[:3, 3]
    np.testing.assert_allclose(estimate.port2base[:3, 3], estimate.tag2base[:3, :3] @ port_origin_in_tag + estimate.tag2base[:3, 3])


def test_tilt_zero_for_untilted_cover() -> None:
    # a cover facing -x of the base (the robot stands at -x): tag z (into the cover) is +x
    rotation = np.column_stack([[0, -1, 0], [0, 0, -1], [1, 0, 0]]).astype(float)
    tag2base = matrix_from_rotation_translation(rotation, [0.5, 0.0, 0.4])
    tilt = cover_tilt(tag2base, reference_normal=[-1.0, 0.0, 0.0])
    assert tilt.angle_deg == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(tilt.normal, [-1.0, 0.0, 0.0])


def test_tilt_angle_axis_and_sign() -> None:
    rotation = np.column_stack([[0, -1, 0], [0, 0, -1], [1, 0, 0]]).astype(float)
    # tilt the cover 12 degrees about the base y axis: its normal turns from -x toward +z
    tilted = Rotation.from_rotvec([0.0, -np.radians(12.0), 0.0]).as_matrix() @ rotation
    tilt = cover_tilt(matrix_from_rotation_translation(tilted, [0.5, 0.0, 0.4]), [-1.0, 0.0, 0.0])
    assert tilt.angle_deg == pytest.approx(12.0)
    np.testing.assert_allclose(tilt.axis, [0.0, -1.0, 0.0], atol=1e-12)
    assert tilt.about([0.0, 1.0, 0.0]) == pytest.approx(-12.0)
    assert tilt.about([0.0, -1.0, 0.0]) == pytest.approx(12.0)
    assert tilt.about([0.0, 0.0, 1.0]) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(InvalidInput):
        tilt.about([-1.0, 0.0, 0.0])


def test_viewing_obliqueness_in_camera_frame() -> None:
    # a tag seen frontally has z along the optical axis: normal -z, so 0 degrees against (0, 0, -1)
    assert cover_tilt(np.eye(4), [0, 0, -1]).angle_deg == pytest.approx(0.0)
    turned = matrix_from_rotvec_translation([np.radians(30.0), 0.0, 0.0], [0.0, 0.0, 0.2])
    assert cover_tilt(turned, [0, 0, -1]).angle_deg == pytest.approx(30.0)
