import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from perception.errors import InvalidInput
from perception.geometry import (
    as_transform, invert_transform, matrix_from_rotvec_translation, pose_error, rotation_angle_deg,
    rotvec_translation_from_matrix, transform_points,
)


def random_transform(rng: np.random.Generator) -> np.ndarray:
    return matrix_from_rotvec_translation(Rotation.random(random_state=rng).as_rotvec(), rng.uniform(-1, 1, 3))


def test_rotvec_round_trip_and_inverse() -> None:
    rng = np.random.default_rng(1)
    for _ in range(50):
        transform = random_transform(rng)
        rotvec, translation = rotvec_translation_from_matrix(transform)
        np.testing.assert_allclose(matrix_from_rotvec_translation(rotvec, translation), transform, atol=1e-12)
        np.testing.assert_allclose(invert_transform(transform) @ transform, np.eye(4), atol=1e-12)


def test_chain_matches_point_mapping() -> None:
    rng = np.random.default_rng(2)
    tag2camera, camera2flange, flange2base = (random_transform(rng) for _ in range(3))
    points = rng.uniform(-0.1, 0.1, (5, 3))
    chained = transform_points(flange2base, transform_points(camera2flange, transform_points(tag2camera, points)))
    np.testing.assert_allclose(transform_points(flange2base @ camera2flange @ tag2camera, points), chained, atol=1e-12)


def test_pose_error_units() -> None:
    truth = np.eye(4)
    estimate = matrix_from_rotvec_translation([0, 0, np.radians(2.0)], [0.003, 0.004, 0.0])
    translation_m, rotation_deg = pose_error(estimate, truth)
    assert translation_m == pytest.approx(0.005)
    assert rotation_deg == pytest.approx(2.0)
    assert rotation_angle_deg(np.diag([1.0, -1.0, -1.0])) == pytest.approx(180.0)


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.eye(3), "4x4"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), "proper rotation"),
        (np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]), "bottom row"),
        (np.full((4, 4), np.nan), "non-finite"),
    ],
)
def test_as_transform_rejects(bad: np.ndarray, message: str) -> None:
    with pytest.raises(InvalidInput, match=message):
        as_transform(bad, "flange2base")
