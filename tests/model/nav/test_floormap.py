import numpy as np
import pytest
import torch

from model.core.config import FloorCropConfig
from model.nav.floormap import (
    RoomMap,
    canonical_to_grid,
    crop_floor_map,
    crop_pixel_centres,
    outside_distance,
    sample_grid,
)
from motion.geometry import rigid_transform


def _room(walkable: np.ndarray, resolution: float = 0.1) -> RoomMap:
    h, w = walkable.shape
    return RoomMap(torch.from_numpy(walkable.astype(np.uint8)), resolution, -0.5 * w * resolution, -0.5 * h * resolution)


def _yaw(angle: float, tx: float = 0.0, tz: float = 0.0) -> np.ndarray:
    return rigid_transform(angle, (tx, 0.0, tz))


def test_identity_crop_reproduces_room_cells():
    rng = np.random.default_rng(0)
    walkable = rng.integers(0, 2, size=(20, 20))
    cfg = FloorCropConfig(size=20, resolution=0.1, interpolation="nearest")
    crop = crop_floor_map(_room(walkable), np.eye(4), cfg)
    np.testing.assert_array_equal(crop.numpy(), walkable)


def test_translated_crop_shifts_and_outside_is_not_walkable():
    walkable = np.zeros((10, 10))
    walkable[2, 7] = 1  # row = z, col = x
    cfg = FloorCropConfig(size=10, resolution=0.1, interpolation="nearest")
    crop = crop_floor_map(_room(walkable), _yaw(0.0, tx=0.3), cfg).numpy()
    # canonical x = world x - 0.3: the cell moves 3 columns left; 3 columns enter from outside.
    assert crop[2, 4] == 1 and crop.sum() == 1
    shifted = crop_floor_map(_room(np.ones((10, 10))), _yaw(0.0, tx=0.3), cfg).numpy()
    assert shifted[:, 7:].sum() == 0 and shifted[:, :7].all()


def test_crop_follows_trajectory_through_canonical_to_world():
    # A wall in world x > 1: a canonical path heading +Z, placed with a 90 degree yaw, walks into it.
    walkable = np.ones((60, 60))
    walkable[:, 40:] = 0  # world x >= 1.0 (origin -3, 0.1 m cells)
    c2w = _yaw(np.pi / 2)
    cfg = FloorCropConfig(size=60, resolution=0.1, interpolation="nearest")
    crop = crop_floor_map(_room(walkable), c2w, cfg)
    centres = crop_pixel_centres(cfg).numpy()
    world_x = c2w[0, 0] * centres[..., 0] + c2w[0, 2] * centres[..., 1] + c2w[0, 3]
    np.testing.assert_array_equal(crop.numpy(), (world_x < 1.0).astype(np.float32))
    # The canonical forward axis (+z) is world +x here: ahead beyond 1 m is blocked.
    grid = canonical_to_grid(torch.tensor([[0.0, 0.5], [0.0, 1.5]]), cfg)
    sampled = torch.nn.functional.grid_sample(crop[None, None], grid[None, None], mode="nearest", align_corners=False)
    assert sampled.flatten().tolist() == [1.0, 0.0]


def test_sample_grid_reads_the_cell_under_each_point():
    cfg = FloorCropConfig(size=8, resolution=0.5)  # spans [-2, 2] m in x and z
    xs = (torch.arange(8) + 0.5) * 0.5 - 2.0
    grid = torch.stack([xs[None].expand(8, 8), xs[:, None].expand(8, 8)])[None]  # channel 0 = x, 1 = z
    xz = torch.tensor([[[0.25, -1.75], [1.25, 0.75], [-0.3, 0.1]]])
    torch.testing.assert_close(sample_grid(grid, xz, cfg)[0], xz[0])



def test_outside_distance_is_zero_on_the_floor_and_grows_off_it():
    walkable = torch.zeros(6, 6)
    walkable[:, :2] = 1.0  # two walkable columns on the left
    distance = outside_distance(walkable, 0.1)
    assert distance.dtype == torch.float32 and distance.shape == (6, 6)
    assert torch.all(distance[:, :2] == 0)
    torch.testing.assert_close(distance[3, 2:], torch.tensor([0.05, 0.15, 0.25, 0.35]))


def test_outside_distance_thresholds_bilinear_crops():
    walkable = torch.tensor([[0.6, 0.4, 0.0]]).expand(3, 3)
    torch.testing.assert_close(outside_distance(walkable, 1.0)[1], torch.tensor([0.0, 0.5, 1.5]))


def test_outside_distance_with_a_clearance_costs_what_the_floor_near_the_edge_lacks():
    walkable = torch.zeros(6, 8)
    walkable[:, :5] = 1.0  # five walkable columns on the left, the edge at x = 0.5 m
    distance = outside_distance(walkable, 0.1, clearance=0.2)
    # The last three floor pixels' centres lie 0.25, 0.15, 0.05 m from the edge.
    torch.testing.assert_close(distance[3, :5], torch.tensor([0.0, 0.0, 0.0, 0.05, 0.15]))
    torch.testing.assert_close(distance[3, 5:], torch.tensor([0.25, 0.35, 0.45]))
    assert torch.equal(outside_distance(walkable, 0.1, clearance=0.0), outside_distance(walkable, 0.1))
    with pytest.raises(ValueError, match="clearance"):
        outside_distance(walkable, 0.1, clearance=-0.1)


def test_outside_distance_refuses_a_crop_without_floor():
    with pytest.raises(ValueError, match="no walkable"):
        outside_distance(torch.zeros(4, 4), 0.1)
