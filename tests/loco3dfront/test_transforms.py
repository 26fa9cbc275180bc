import numpy as np
import pytest

from loco3dfront.transforms import to_world_matrix, yaw_quaternion
from motion.geometry import rigid_transform, transform_points


def test_world_matrix_is_translate_rotate_scale():
    matrix = to_world_matrix([1.0, 2.0, 3.0], yaw_quaternion(np.pi / 2), [2.0, 1.0, 0.5])
    # Model +x (scaled by 2) turns to world -z under a +90 degree yaw; model +z (x0.5) to +x.
    points = transform_points(matrix, np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]))
    np.testing.assert_allclose(points, [[1.0, 2.0, 1.0], [1.5, 2.0, 3.0], [1.0, 3.0, 3.0]], atol=1e-12)


def test_quaternion_is_xyzw():
    # [x, y, z, w] = identity; reading it as [w, x, y, z] would be a 180 degree turn about x.
    np.testing.assert_allclose(to_world_matrix([0, 0, 0], [0, 0, 0, 1], [1, 1, 1]), np.eye(4))


def test_yaw_turns_front_towards_sin_cos():
    angle = 0.3
    front = transform_points(to_world_matrix([0, 0, 0], yaw_quaternion(angle), [1, 1, 1]), np.array([[0, 0, 1.0]]))
    np.testing.assert_allclose(front[0], [np.sin(angle), 0, np.cos(angle)], atol=1e-12)


def test_yaw_quaternion_agrees_with_the_yaw_matrix():
    np.testing.assert_allclose(to_world_matrix([1, 2, 3], yaw_quaternion(0.8), [1, 1, 1]),
                               rigid_transform(0.8, (1, 2, 3)), atol=1e-12)


@pytest.mark.parametrize("pos,rot,scale", [([0, 0], [0, 0, 0, 1], [1, 1, 1]), ([0, 0, 0], [0, 0, 0, 0], [1, 1, 1]), ([0, np.nan, 0], [0, 0, 0, 1], [1, 1, 1])])
def test_bad_transforms_raise(pos, rot, scale):
    with pytest.raises(ValueError):
        to_world_matrix(pos, rot, scale)
