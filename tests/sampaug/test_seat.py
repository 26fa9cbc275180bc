import numpy as np
import pytest
import trimesh

from motion.geometry import rigid_transform
from sampaug.chairs import KINDS, build_chair, sample_chair_spec
from sampaug.seat import NoSeatError, find_seat


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_seat_and_back_of_each_procedural_kind(kind):
    mesh, meta = build_chair(sample_chair_spec(np.random.default_rng(3), KINDS[kind]))
    yaw = 0.9
    to_world = rigid_transform(yaw, [1.0, 0.0, -2.0])
    seat = find_seat(mesh.copy().apply_transform(to_world), to_world, 0.0)
    assert abs(seat.height - meta.seat_height) < 0.01
    x0, x1, z0, z1 = meta.seat_rect
    centre_model = np.array([(x0 + x1) / 2, (z0 + z1) / 2])
    expected = rigid_transform(yaw, [1.0, 0.0, -2.0]) @ [centre_model[0], 0, centre_model[1], 1]
    assert np.linalg.norm(seat.centre - expected[[0, 2]]) < 0.1
    if meta.back_front_z is None:
        assert seat.forward is None
    else:
        np.testing.assert_allclose(seat.forward, [np.sin(yaw), np.cos(yaw)], atol=1e-6)


def test_the_back_comes_from_the_geometry_not_the_convention():
    mesh, _ = build_chair(sample_chair_spec(np.random.default_rng(1), KINDS["dining"]))
    mesh.apply_transform(rigid_transform(np.pi, [0, 0, 0]))  # a library whose seats face -z
    seat = find_seat(mesh, np.eye(4), 0.0)
    np.testing.assert_allclose(seat.forward, [0.0, -1.0], atol=1e-6)


def test_a_box_too_low_or_too_small_has_no_seat():
    with pytest.raises(NoSeatError, match="no surface"):
        find_seat(trimesh.creation.box((1.0, 0.1, 1.0)), np.eye(4), -0.05)
    post = trimesh.creation.box((0.1, 0.45, 0.1))
    post.apply_translation([0, 0.225, 0])
    with pytest.raises(NoSeatError):
        find_seat(post, np.eye(4), 0.0)
