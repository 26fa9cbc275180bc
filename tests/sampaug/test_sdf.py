import numpy as np
import pytest
import torch

from sampaug.chairs import KINDS, build_chair, sample_chair_spec
from sampaug.sdf import GridSDFBatch, compute_chair_sdf, exact_signed_distance


@pytest.fixture(scope="module")
def chair():
    mesh, _ = build_chair(sample_chair_spec(np.random.default_rng(4), KINDS["dining"]))
    return mesh, compute_chair_sdf(mesh, "dining", resolution=48)


def test_exact_sign_convention():
    import trimesh

    box = trimesh.creation.box((1.0, 1.0, 1.0))
    assert exact_signed_distance(box, np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])) == pytest.approx([-0.5, 0.5])


def test_trilinear_grid_agrees_with_exact_within_spacing(chair):
    mesh, sdf = chair
    points = np.random.default_rng(0).uniform(sdf.lower, sdf.upper, size=(4000, 3))
    exact = exact_signed_distance(mesh, points)
    sampled, gradient = GridSDFBatch.from_chairs([sdf]).sample(torch.tensor(points, dtype=torch.float32)[None])
    error = np.abs(sampled[0].numpy() - exact)
    assert error.max() < sdf.spacing.min()
    assert np.median(error) < 0.1 * sdf.spacing.min()
    # Away from the surface the gradient is the unit outward normal direction.
    far = np.abs(exact) > 2 * sdf.spacing.max()
    assert np.median(np.linalg.norm(gradient[0].numpy()[far], axis=1)) == pytest.approx(1.0, abs=0.1)


def test_outside_the_grid_is_positive_and_grows(chair):
    _, sdf = chair
    batch = GridSDFBatch.from_chairs([sdf])
    points = torch.tensor([[[0.0, 3.0, 0.0], [0.0, 5.0, 0.0]]], dtype=torch.float32)
    values, _ = batch.sample(points)
    assert 0 < values[0, 0] < values[0, 1]
    assert values[0, 1] - values[0, 0] == pytest.approx(2.0, abs=1e-4)


def test_batch_samples_each_chair_in_its_own_grid(chair):
    mesh, sdf = chair
    stool, _ = build_chair(sample_chair_spec(np.random.default_rng(5), KINDS["stool"]))
    stool_sdf = compute_chair_sdf(stool, "stool", resolution=48)
    points = np.random.default_rng(1).uniform(-0.3, 0.3, size=(2, 50, 3)) + [0.0, 0.4, 0.0]
    values, _ = GridSDFBatch.from_chairs([sdf, stool_sdf]).sample(torch.tensor(points, dtype=torch.float32))
    for index, m in enumerate((mesh, stool)):
        assert np.abs(values[index].numpy() - exact_signed_distance(m, points[index])).max() < 0.02


def test_grids_of_different_shape_are_refused(chair):
    mesh, sdf = chair
    with pytest.raises(ValueError, match="differ in shape"):
        GridSDFBatch.from_chairs([sdf, compute_chair_sdf(mesh, "coarse", resolution=16)])


def test_grid_batch_moves_to_a_device_and_samples_alike():
    mesh, _ = build_chair(sample_chair_spec(np.random.default_rng(1), KINDS["dining"]))
    grids = GridSDFBatch.from_chairs([compute_chair_sdf(mesh, "c", resolution=12)])
    moved = grids.to("cpu")
    points = torch.rand(1, 5, 3, dtype=torch.float32)
    assert moved.model_ids == grids.model_ids and moved.volumes.device.type == "cpu"
    torch.testing.assert_close(moved.sample(points)[0], grids.sample(points)[0])
