import numpy as np
import pytest

from motion.geometry import (
    MIRROR_X,
    mirror_transform,
    rigid_transform,
    rotate_about_y,
    transform_points,
    yaw_matrix,
    yaw_translation_fit,
)


def test_positive_yaw_turns_z_towards_x():
    angle = 0.3
    c, s = np.cos(angle), np.sin(angle)
    np.testing.assert_allclose(yaw_matrix(angle) @ [0.0, 0.0, 1.0], [s, 0.0, c], atol=1e-15)
    np.testing.assert_allclose(yaw_matrix(angle) @ [1.0, 0.0, 0.0], [c, 0.0, -s], atol=1e-15)
    # x' = c x + s z, z' = -s x + c z; y untouched.
    np.testing.assert_allclose(yaw_matrix(angle) @ [2.0, 5.0, 3.0], [c * 2 + s * 3, 5.0, -s * 2 + c * 3])
    np.testing.assert_allclose(yaw_matrix(np.pi / 2) @ [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], atol=1e-15)


def test_yaw_matrix_is_a_proper_rotation_and_batches():
    yaws = np.array([[0.0, 0.5, -1.0], [2.0, np.pi, 4.0]])
    batch = yaw_matrix(yaws)
    assert batch.shape == (2, 3, 3, 3)
    for index in np.ndindex(yaws.shape):
        np.testing.assert_array_equal(batch[index], yaw_matrix(float(yaws[index])))
    np.testing.assert_allclose(batch @ np.swapaxes(batch, -1, -2), np.broadcast_to(np.eye(3), batch.shape), atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(batch), 1.0)
    np.testing.assert_array_equal(yaw_matrix(0.0), np.eye(3))


def test_rotate_about_y_is_the_matrix_applied_and_broadcasts():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(4, 5, 3))
    angles = rng.uniform(-np.pi, np.pi, size=(4, 1))
    rotated = rotate_about_y(points, angles)
    assert rotated.shape == points.shape
    np.testing.assert_allclose(rotated, np.einsum("aij,abj->abi", yaw_matrix(angles[:, 0]), points), atol=1e-12)
    np.testing.assert_allclose(rotate_about_y([0.0, 0.0, 1.0], 0.4), [np.sin(0.4), 0.0, np.cos(0.4)])


def test_rigid_transform_rotates_then_translates():
    matrix = rigid_transform(np.pi / 2, (1.0, 2.0, 3.0))
    assert matrix.shape == (4, 4) and matrix.dtype == np.float64
    np.testing.assert_array_equal(matrix[3], [0.0, 0.0, 0.0, 1.0])
    # Canonical forward +Z becomes +X, then moves by the translation.
    np.testing.assert_allclose(transform_points(matrix, np.array([[0.0, 0.0, 1.0]])), [[2.0, 2.0, 3.0]], atol=1e-12)
    batch = rigid_transform(np.array([0.0, 1.0]), np.array([[0.0, 0.0, 0.0], [1.0, 0.0, -1.0]]))
    assert batch.shape == (2, 4, 4)
    np.testing.assert_array_equal(batch[1], rigid_transform(1.0, (1.0, 0.0, -1.0)))
    np.testing.assert_array_equal(batch[0], np.eye(4))


def test_transform_points_keeps_leading_shape_and_inverts():
    rng = np.random.default_rng(1)
    points = rng.normal(size=(6, 22, 3))
    matrix = rigid_transform(0.7, (0.5, -0.2, 3.0))
    moved = transform_points(matrix, points)
    assert moved.shape == points.shape
    np.testing.assert_allclose(transform_points(np.linalg.inv(matrix), moved), points, atol=1e-12)


def test_mirror_negates_x():
    np.testing.assert_allclose(transform_points(MIRROR_X, np.array([[1.0, 2, 3]])), [[-1.0, 2, 3]])


def test_mirror_transform_places_the_mirrored_motion_in_the_mirrored_room():
    rng = np.random.default_rng(2)
    canonical = rng.normal(size=(10, 3))
    to_world = rigid_transform(0.9, (1.5, 0.2, -0.7))
    mirrored = mirror_transform(to_world)
    np.testing.assert_allclose(mirrored, MIRROR_X @ to_world @ MIRROR_X)
    np.testing.assert_allclose(
        transform_points(mirrored, transform_points(MIRROR_X, canonical)),
        transform_points(MIRROR_X, transform_points(to_world, canonical)), atol=1e-12)
    # Still a yaw plus translation: the yaw is negated, the translation's x too.
    np.testing.assert_allclose(mirrored, rigid_transform(-0.9, (-1.5, 0.2, -0.7)), atol=1e-12)
    np.testing.assert_allclose(mirror_transform(mirrored), to_world, atol=1e-15)


@pytest.mark.parametrize("yaw", [0.0, 0.4, -2.5, 3.1])
def test_yaw_translation_fit_recovers_a_placement(yaw):
    rng = np.random.default_rng(3)
    source = rng.normal(size=(5, 22, 3))
    truth = rigid_transform(yaw, (0.3, 0.1, -2.0))
    fitted = yaw_translation_fit(source, transform_points(truth, source))
    np.testing.assert_allclose(fitted, truth, atol=1e-12)
    noisy = transform_points(truth, source) + rng.normal(0.0, 1e-3, size=source.shape)
    np.testing.assert_allclose(yaw_translation_fit(source, noisy), truth, atol=5e-3)
