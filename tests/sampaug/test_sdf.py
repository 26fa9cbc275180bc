import numpy as np
import pytest
import torch

from sampaug.chairs import KINDS, build_chair, sample_chair_spec
from sampaug.sdf import GridSDFBatch, MeshSDFBatch, compute_chair_sdf, exact_signed_distance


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


def test_mesh_sdf_is_exact_near_the_chair_and_a_lower_bound_far_from_it(chair):
    mesh, _ = chair
    stool, _ = build_chair(sample_chair_spec(np.random.default_rng(5), KINDS["stool"]))
    batch = MeshSDFBatch.from_meshes([mesh, stool])
    rng = np.random.default_rng(2)
    for index, m in enumerate((mesh, stool)):
        near = rng.uniform(m.bounds[0], m.bounds[1], size=(500, 3))
        far = m.bounds[1] + rng.uniform(0.2, 2.0, size=(100, 3))
        points = torch.tensor(np.stack([np.concatenate([near, far])] * 2), dtype=torch.float64)
        values, gradient = batch.sample(points)
        exact = exact_signed_distance(m, points[index].numpy())
        np.testing.assert_allclose(values[index, :500].numpy(), exact[:500], atol=1e-4)
        assert (values[index, 500:].numpy() > 0).all() and (values[index, 500:].numpy() <= exact[500:] + 1e-4).all()
        np.testing.assert_allclose(np.linalg.norm(gradient[index].numpy(), axis=-1), 1.0, atol=1e-6)


def test_mesh_sdf_reads_the_full_depth_inside_a_thin_seat_where_the_grid_flattens_it():
    import trimesh

    seat = trimesh.creation.box((0.5, 0.07, 0.5))  # a 7 cm slab: 3.5 cm deep at its middle plane
    point = torch.zeros(1, 1, 3, dtype=torch.float64)
    exact, _ = MeshSDFBatch.from_meshes([seat]).sample(point)
    grid, _ = GridSDFBatch.from_chairs([compute_chair_sdf(seat, "seat", 48, 0.3)]).sample(point.float())
    assert float(exact) == pytest.approx(-0.035, abs=1e-5)
    assert float(grid) > -0.03  # trilinear sampling between nodes 2.3 cm apart


def test_mesh_sdf_gradient_is_the_derivative_of_its_distance(chair):
    mesh, _ = chair
    batch = MeshSDFBatch.from_meshes([mesh])
    points = torch.tensor(np.random.default_rng(3).uniform(mesh.bounds[0], mesh.bounds[1], size=(1, 200, 3)),
                          requires_grad=True)
    values, gradient = batch.sample(points)
    weights = torch.linspace(-1.0, 1.0, 200, dtype=torch.float64)[None]
    grad, = torch.autograd.grad((values * weights).sum(), points)
    torch.testing.assert_close(grad, weights[..., None] * gradient)
    # A small step along the gradient raises the distance by its length (except where the step
    # crosses the medial axis, where the closest part of the surface changes).
    moved, _ = batch.sample(points.detach() + 1e-4 * gradient.detach())
    rise = (moved - values.detach())[0, (values.detach().abs() > 1e-3)[0]].numpy()
    assert np.mean(np.abs(rise - 1e-4) < 5e-6) > 0.95


def test_a_distance_grid_makes_the_same_sdf_in_a_quarter_of_the_bytes(chair):
    from sampaug.sdf import distance_grid

    mesh, sdf = chair
    grid = distance_grid(mesh, resolution=48)
    again = grid.sdf("dining")
    assert grid.distance.dtype == np.float32  # open3d's distances are float32: kept exactly
    assert grid.distance.nbytes * 4 == sdf.values.nbytes
    assert np.array_equal(again.values, sdf.values)
    assert np.array_equal(again.lower, sdf.lower) and np.array_equal(again.upper, sdf.upper)
