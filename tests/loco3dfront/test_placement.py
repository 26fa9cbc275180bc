from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial.distance import pdist
from shapely.geometry import Point, box

from loco3dfront.placement import (
    Placement,
    PlacementConfig,
    PlacementFailure,
    safe_diameter,
    feet_stay_on_floor,
    foot_valid_translations,
    place_in_room,
)
from motion.geometry import transform_points, yaw_matrix
from motion.skeleton import FOOT_JOINTS, target_skeleton_positions


@dataclass
class GridMap:
    """A minimal floor map with the FloorMap fields placement reads."""

    walkable: np.ndarray
    floor: np.ndarray
    signed_distance: np.ndarray
    height_min: np.ndarray
    height_max: np.ndarray
    origin: tuple[float, float]
    resolution: float


def grid_map(size_m: float, obstacles: list[tuple[float, float, float, float, float, float]],
             res: float = 0.05, length_m: float | None = None) -> GridMap:
    """Room [0,size] x [0,length] (x, z) with box obstacles (x0, z0, x1, z1, y0, y1).

    Obstacles starting below 1 m block walking; higher ones (overhangs) only the body.
    """
    cols, rows = int(round(size_m / res)), int(round((length_m or size_m) / res))
    zz, xx = np.meshgrid((np.arange(rows) + 0.5) * res, (np.arange(cols) + 0.5) * res, indexing="ij")
    hmin = np.full((rows, cols), np.inf, dtype=np.float32)
    hmax = np.full((rows, cols), -np.inf, dtype=np.float32)
    blocked = np.zeros((rows, cols), bool)
    for x0, z0, x1, z1, y0, y1 in obstacles:
        cells = (xx >= x0) & (xx <= x1) & (zz >= z0) & (zz <= z1)
        hmin[cells] = np.minimum(hmin[cells], y0)
        hmax[cells] = np.maximum(hmax[cells], y1)
        if y0 < 1.0:
            blocked |= cells
    walkable = ~blocked
    inside = ndimage.distance_transform_edt(np.pad(walkable, 1)) [1:-1, 1:-1] * res
    outside = ndimage.distance_transform_edt(~walkable) * res
    sdf = np.where(walkable, inside, -outside).astype(np.float32)
    return GridMap(walkable, np.ones((rows, cols), bool), sdf, hmin, hmax, (0.0, 0.0), res)


def straight_walk(length_m: float, frames: int = 80) -> np.ndarray:
    """Rest skeleton facing +Z translated along +Z, floored (a stand-in for a real clip)."""
    rest = target_skeleton_positions().copy()
    rest -= rest[0] * np.array([1, 0, 1])
    across = rest[2] - rest[1] + rest[17] - rest[16]
    forward = np.cross([0.0, 1.0, 0.0], across)
    heading = np.arctan2(forward[0], forward[2])
    rest = rest @ yaw_matrix(-heading).T
    rest[:, 1] -= rest[:, 1].min()
    path = np.linspace(0.0, length_m, frames)
    joints = np.repeat(rest[None], frames, axis=0)
    joints[:, :, 2] += path[:, None]
    return joints


def test_foot_valid_translations_equal_bruteforce():
    rng = np.random.default_rng(0)
    unsafe = (rng.random((30, 40)) < 0.05).astype(np.float32)
    offsets = np.unique(rng.integers(-6, 7, size=(25, 2)), axis=0)
    fast = foot_valid_translations(unsafe, offsets)
    slow = np.zeros_like(fast)
    for r in range(30):
        for c in range(40):
            rr, cc = r + offsets[:, 0], c + offsets[:, 1]
            inside = (rr >= 0) & (rr < 30) & (cc >= 0) & (cc < 40)
            slow[r, c] = inside.all() and not unsafe[rr, cc].any()
    np.testing.assert_array_equal(fast, slow)
    assert slow.any() and not slow.all()
    # A batch with a wider kernel (too wide to fit) and a shifted one gives the same per-kernel masks.
    wide = np.array([[0, -25], [0, 25]])
    shifted = offsets + np.array([3, -2])
    batch = foot_valid_translations(unsafe, [offsets, wide, shifted])
    np.testing.assert_array_equal(batch[0], slow)
    assert not batch[1].any()
    np.testing.assert_array_equal(batch[2], foot_valid_translations(unsafe, shifted))
    np.testing.assert_array_equal(batch[2][:-3, 2:], slow[3:, :-2])


def test_placement_is_collision_free_by_geometry():
    table = (1.0, 1.0, 2.0, 2.0, 0.0, 0.75)
    room = grid_map(4.0, [table])
    joints = straight_walk(1.5)
    result = place_in_room(joints, room, np.random.default_rng(3))
    assert isinstance(result, Placement)
    world = transform_points(result.canonical_to_world, joints)
    free = box(0, 0, 4, 4).difference(box(*table[:4]))
    for p in world[:, FOOT_JOINTS].reshape(-1, 3):
        assert free.contains(Point(p[0], p[2]))
        assert free.boundary.distance(Point(p[0], p[2])) >= 0.05
    assert result.candidates_evaluated % (6 * 80 * 80) == 0  # whole yaw batches over all cells


def test_too_long_clip_fails_with_reason():
    room = grid_map(3.0, [])
    result = place_in_room(straight_walk(6.0), room, np.random.default_rng(0))
    assert isinstance(result, PlacementFailure)
    assert result.reason == "room_too_small" and result.body_checks == 0
    assert result.candidates_evaluated == PlacementConfig().num_yaws * 60 * 60  # all ruled out at once
    # Far enough corners, but only 25 cm strips around a table: the search finds no foot place.
    ring = grid_map(3.0, [(0.25, 0.25, 2.75, 2.75, 0.0, 0.75)])
    result = place_in_room(straight_walk(2.5), ring, np.random.default_rng(0))
    assert isinstance(result, PlacementFailure)
    assert result.reason == "no_foot_placement" and result.candidates_evaluated > 0


def testsafe_diameter_is_the_largest_distance_between_safe_cells():
    rng = np.random.default_rng(4)
    for _ in range(5):
        safe = rng.random((23, 31)) < 0.1
        cells = np.argwhere(safe).astype(float)
        assert np.isclose(safe_diameter(safe, 0.05), pdist(cells).max() * 0.05)
    assert safe_diameter(np.zeros((4, 4), bool), 0.05) == -np.inf


def test_arms_may_pass_over_a_low_table_but_not_through_a_shelf():
    # A 0.9 m wide corridor along z with furniture against the x = 0 wall: the feet fit beside
    # it, so only the body check can tell a low table (arms above it) from a shelf overhang.
    joints = straight_walk(1.0)
    table = grid_map(0.9, [(0.0, 0.0, 0.3, 3.0, 0.0, 0.45)], length_m=3.0)
    shelf = grid_map(0.9, [(0.0, 0.0, 0.3, 3.0, 0.0, 0.45), (0.0, 0.0, 0.45, 3.0, 1.0, 1.8)],
                     length_m=3.0)
    placed = place_in_room(joints, table, np.random.default_rng(1))
    assert isinstance(placed, Placement)
    failed = place_in_room(joints, shelf, np.random.default_rng(1))
    assert isinstance(failed, PlacementFailure) and failed.reason == "body_collision"


def test_feet_on_floor_rule():
    joints = straight_walk(1.0)
    assert feet_stay_on_floor(joints, PlacementConfig()) is None
    floating = joints.copy()
    floating[20:40, :, 1] += 0.3
    assert feet_stay_on_floor(floating, PlacementConfig()) == "feet_leave_floor"
    sunk = joints.copy()
    sunk[:, :, 1] -= 0.05
    assert feet_stay_on_floor(sunk, PlacementConfig()) == "feet_below_floor"


def test_same_rng_same_placement():
    room = grid_map(4.0, [(1.0, 1.0, 2.0, 2.0, 0.0, 0.75)])
    joints = straight_walk(1.5)
    a = place_in_room(joints, room, np.random.default_rng(7))
    b = place_in_room(joints, room, np.random.default_rng(7))
    np.testing.assert_array_equal(a.canonical_to_world, b.canonical_to_world)
