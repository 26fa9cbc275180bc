import numpy as np
import pytest
import torch
import trimesh

from sampaug.bps import bps_distances, bps_human, make_basis, object_center


def test_basis_is_uniform_inside_the_ball_and_seeded():
    basis = make_basis(n=1024, radius=1.0, seed=7)
    assert basis.shape == (1024, 3) and basis.dtype == np.float32
    radii = np.linalg.norm(basis, axis=1)
    assert radii.max() <= 1.0
    # Uniform in volume: P(r < 0.5) = 1/8, and points are not on the surface.
    assert np.mean(radii < 0.5) == pytest.approx(1 / 8, abs=0.03)
    assert np.mean(radii > 0.99) < 0.05
    assert np.array_equal(basis, make_basis(seed=7))
    assert not np.array_equal(basis, make_basis(seed=8))


def test_object_distances_mesh_and_points_agree():
    box = trimesh.creation.box((0.5, 0.8, 0.5)).apply_translation((2.0, 0.4, -1.0))
    basis = make_basis(n=256, seed=0)
    from_mesh = bps_distances(basis, box)
    surface = box.sample(20000, seed=0)
    from_points = bps_distances(basis, surface, center=object_center(box))
    assert from_mesh.shape == (256,)
    assert np.abs(from_mesh - from_points).max() < 0.03
    # The basis is centred on the box centre: a basis point at the centre is 0.25 m from the surface.
    centre_distance = bps_distances(np.zeros((1, 3), np.float32), box)
    assert centre_distance[0] == pytest.approx(0.25, abs=1e-5)


def test_human_distances_are_nearest_joint_distances():
    basis = torch.tensor(make_basis(n=64, seed=1))
    joints = torch.randn(5, 22, 3, dtype=torch.float64)
    center = torch.tensor([0.5, 0.0, -0.2], dtype=torch.float64)
    features = bps_human(basis, joints, center)
    assert features.shape == (5, 64)
    brute = np.linalg.norm((basis.double() + center).numpy()[None, :, None] - joints.numpy()[:, None], axis=-1).min(-1)
    assert np.allclose(features.numpy(), brute)
    joints.requires_grad_(True)
    bps_human(basis, joints).sum().backward()
    assert joints.grad is not None and torch.isfinite(joints.grad).all()
