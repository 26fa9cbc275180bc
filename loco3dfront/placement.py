"""Collision-free placement of a canonical locomotion clip into a room's floor map.

Candidates are every floor-map cell centre as the canonical origin, times `num_yaws` yaw angles.
A room whose safe cells are never as far apart as the clip's feet is refused before any search.
The foot test for all translations of one yaw ANDs the safe-cell mask shifted by each of the
clip's foot-cell offsets (a translation is valid when no foot cell of any frame lands on an
unsafe cell), extreme offsets first and on the shrinking box of origins still valid; the
survivors are then checked whole-body against the 2.5-D obstacle map in vectorised batches, in
a seeded random order, and the first valid one is the placement. Yaw batches are visited in a
seeded random order and the search stops at the first batch that yields a placement, so easy
rooms cost one batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.distance import pdist

from motion.geometry import rigid_transform, rotate_about_y
from motion.skeleton import FOOT_JOINTS, NUM_JOINTS

_BODY_JOINTS = np.array([j for j in range(NUM_JOINTS) if j not in FOOT_JOINTS])
_OFFSET_CHUNK = 8  # offsets AND-ed before the first crop; each later chunk is 4 times longer
_FIRST_BODY_BATCH = 8
_COARSE_STEP = 4


@dataclass(frozen=True)
class PlacementConfig:
    """Placement rules (defaults: the official Loco-3D-FRONT margin of 5 cm for the feet)."""

    num_yaws: int = 36
    yaw_batch: int = 6
    foot_margin: float = 0.05
    body_clearance: float = 0.02
    max_body_checks: int = 512  # whole-body checks per room attempt, over all yaw batches
    body_batch: int = 64
    floor_contact_height: float = 0.05
    max_airborne_frames: int = 10
    max_below_floor: float = 0.01


@dataclass(frozen=True)
class Placement:
    """An accepted placement: `canonical_to_world` maps canonical motion coordinates to the room."""

    yaw: float
    translation_xz: tuple[float, float]
    canonical_to_world: np.ndarray
    candidates_evaluated: int
    body_checks: int


@dataclass(frozen=True)
class PlacementFailure:
    """No valid candidate in this room (`candidates_evaluated`: those ruled out, every one of a
    room refused as too small)."""

    reason: str
    candidates_evaluated: int
    body_checks: int


def feet_stay_on_floor(joints: np.ndarray, config: PlacementConfig) -> str | None:
    """None when the clip's feet stay on the floor (y = 0), else the reason."""
    foot_height = joints[:, FOOT_JOINTS, 1]
    if foot_height.min() < -config.max_below_floor:
        return "feet_below_floor"
    airborne = foot_height.min(axis=1) > config.floor_contact_height
    longest, run = 0, 0
    for flag in airborne:
        run = run + 1 if flag else 0
        longest = max(longest, run)
    if longest > config.max_airborne_frames:
        return "feet_leave_floor"
    return None


def _foot_offsets(feet: np.ndarray, yaws: np.ndarray, resolution: float) -> list[np.ndarray]:
    """Per yaw, the unique integer (row, col) offsets of the rotated foot points (M, 3) from the
    origin cell, extreme ones first (they rule out most origins soonest)."""
    rotated = rotate_about_y(feet[None], np.asarray(yaws)[:, None])
    # A point at offset q from a cell centre lies in the cell floor(q / res + 0.5) away.
    offsets = np.floor(rotated[..., [2, 0]] / resolution + 0.5).astype(np.int64)
    low = offsets.reshape(-1, 2).min(axis=0)
    rows, cols = (offsets.reshape(-1, 2).max(axis=0) - low + 1)
    keys = (offsets[..., 0] - low[0]) * cols + (offsets[..., 1] - low[1])
    keys = np.unique(keys + np.arange(len(yaws))[:, None] * (rows * cols))
    which, cell = np.divmod(keys, rows * cols)
    unique = np.stack([cell // cols + low[0], cell % cols + low[1]], axis=-1)
    result = []
    for per_yaw in np.split(unique, np.flatnonzero(np.diff(which)) + 1):
        spread = ((per_yaw - per_yaw.mean(axis=0)) ** 2).sum(axis=1)
        result.append(per_yaw[np.argsort(-spread, kind="stable")])
    return result


def foot_valid_translations(unsafe: np.ndarray, offsets: list[np.ndarray] | np.ndarray) -> np.ndarray:
    """Origin cells for which no offset lands on an unsafe or outside cell.

    Args:
        unsafe: (H, W), nonzero on unsafe cells.
        offsets: one (K, 2) integer (row, col) offset array, or a list of them (one per yaw).

    Returns:
        (H, W) bool for one offset array, (B, H, W) for a list. Per offset array, the safe mask
        shifted by each offset is AND-ed into the origins whose whole offset box lies inside the
        grid (off-grid cells are unsafe), in growing chunks: after each chunk the work shrinks
        to the bounding box of the origins still valid, and stops when none is.
    """
    single = isinstance(offsets, np.ndarray)
    batch = [offsets] if single else offsets
    safe = np.asarray(unsafe) == 0
    height, width = safe.shape
    valid = np.zeros((len(batch), height, width), dtype=bool)
    for k, o in enumerate(batch):
        (r0, c0), (r1, c1) = -o.min(axis=0), (height, width) - o.max(axis=0)
        if r1 <= r0 or c1 <= c0:
            continue
        region = np.ones((r1 - r0, c1 - c0), dtype=bool)
        pairs, start, size = o.tolist(), 0, _OFFSET_CHUNK
        while start < len(pairs):
            for dr, dc in pairs[start : start + size]:
                region &= safe[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
            start, size = start + size, 4 * size
            rows, cols = np.flatnonzero(region.any(axis=1)), np.flatnonzero(region.any(axis=0))
            if not len(rows):
                break
            region = region[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
            r0, r1, c0, c1 = r0 + rows[0], r0 + rows[-1] + 1, c0 + cols[0], c0 + cols[-1] + 1
        else:
            valid[k, r0:r1, c0:c1] = region
    return valid[0] if single else valid


def _diameter(points: np.ndarray) -> float:
    """Largest distance between two of the (M, 2) points (0 for fewer than two): between two
    convex hull vertices, or any two points when the hull is degenerate (collinear points)."""
    if len(points) < 2:
        return 0.0
    try:
        points = points[ConvexHull(points).vertices]
    except QhullError:
        pass
    return float(pdist(points).max())


def safe_diameter(safe: np.ndarray, resolution: float) -> float:
    """Largest distance (m) between two safe cell centres: only each row's first and last safe
    cell can be farthest apart."""
    rows = np.flatnonzero(safe.any(axis=1))
    if not len(rows):
        return -np.inf
    first = safe[rows].argmax(axis=1)
    last = safe.shape[1] - 1 - safe[rows, ::-1].argmax(axis=1)
    cells = np.concatenate([np.stack([rows, first], -1), np.stack([rows, last], -1)])
    return _diameter(cells.astype(np.float64)) * resolution


def _body_collides(
    world: np.ndarray, floor_map, inside_room: np.ndarray, clearance: float
) -> np.ndarray:
    """(B,) True where any joint leaves the room or any non-foot joint enters an obstacle."""
    res = floor_map.resolution
    ox, oz = floor_map.origin
    cols = np.floor((world[..., 0] - ox) / res).astype(np.int64)
    rows = np.floor((world[..., 2] - oz) / res).astype(np.int64)
    height, width = inside_room.shape
    in_bounds = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    rows_c, cols_c = np.clip(rows, 0, height - 1), np.clip(cols, 0, width - 1)
    outside = ~in_bounds | ~inside_room[rows_c, cols_c]
    body_rows, body_cols = rows_c[:, :, _BODY_JOINTS], cols_c[:, :, _BODY_JOINTS]
    y = world[:, :, _BODY_JOINTS, 1]
    hmin = floor_map.height_min[body_rows, body_cols]
    hmax = floor_map.height_max[body_rows, body_cols]
    inside_obstacle = (y >= hmin - clearance) & (y <= hmax + clearance)
    return outside.reshape(len(world), -1).any(axis=1) | inside_obstacle.reshape(
        len(world), -1
    ).any(axis=1)


def place_in_room(
    joints: np.ndarray,
    floor_map,
    rng: np.random.Generator,
    config: PlacementConfig = PlacementConfig(),
) -> Placement | PlacementFailure:
    """Place canonical joints (N, 22, 3) in a room, or say why it does not fit.

    Args:
        joints: canonical motion (first-frame pelvis at the xz origin facing +Z, floor y = 0).
        floor_map: the room's `loco3dfront.floormap.FloorMap`.
        rng: the item's generator (yaw grid offset and candidate order).
        config: placement rules.
    """
    res = floor_map.resolution
    # A foot anywhere in a cell is within half a diagonal of its centre, where the distance
    # is sampled: the cell threshold is raised so that the true clearance is >= the margin.
    threshold = config.foot_margin + res * np.sqrt(0.5)
    unsafe = floor_map.signed_distance < threshold
    inside_room = floor_map.floor
    feet = joints[:, FOOT_JOINTS].reshape(-1, 3)
    # Two foot points D apart land in safe cells whose centres are >= D - res * sqrt(2) apart:
    # a room whose safe cells are never that far apart cannot take the clip at any yaw.
    if safe_diameter(~unsafe, res) < _diameter(feet[:, [0, 2]]) - res * np.sqrt(2.0) - 1e-9:
        return PlacementFailure("room_too_small", config.num_yaws * unsafe.size, 0)
    step = 2 * np.pi / config.num_yaws
    yaws = rng.uniform(0.0, step) + np.arange(config.num_yaws) * step
    # Batches of neighbouring yaws share a tight kernel box; batches are visited in random order.
    batches = [yaws[k : k + config.yaw_batch] for k in range(0, config.num_yaws, config.yaw_batch)]
    evaluated = checked = 0
    any_foot = False
    for b in rng.permutation(len(batches)):
        batch_yaws = batches[b]
        valid = foot_valid_translations(unsafe, _foot_offsets(feet, batch_yaws, res))
        evaluated += int(valid.size)
        candidates = np.argwhere(valid)
        any_foot |= len(candidates) > 0
        budget = config.max_body_checks - checked
        placement = _first_body_free(joints, floor_map, inside_room, batch_yaws, candidates, rng, budget, config)
        checked += placement[1]
        if placement[0] is not None:
            yaw, tx, tz = placement[0]
            matrix = rigid_transform(yaw, (tx, 0.0, tz))
            return Placement(yaw, (tx, tz), matrix, evaluated, checked)
    reason = "body_collision" if any_foot else "no_foot_placement"
    return PlacementFailure(reason, evaluated, checked)


def _first_body_free(
    joints: np.ndarray, floor_map, inside_room: np.ndarray, yaws: np.ndarray,
    candidates: np.ndarray, rng: np.random.Generator, budget: int, config: PlacementConfig,
) -> tuple[tuple[float, float, float] | None, int]:
    """The first foot-valid candidate (yaw index, row, col), in seeded random order, whose whole
    body is free, checking at most `budget`; with the number of candidates checked.

    Batches grow from `_FIRST_BODY_BATCH` to `config.body_batch` (most rooms take one of the
    first candidates), and each batch is screened on every `_COARSE_STEP`-th frame first: a
    candidate colliding there collides, the others get the check on every frame.
    """
    res = floor_map.resolution
    order = rng.permutation(len(candidates))[: max(0, budget)]
    checked, start, size = 0, 0, min(_FIRST_BODY_BATCH, config.body_batch)
    while start < len(order):
        batch = candidates[order[start : start + size]]
        start, size = start + len(batch), min(2 * size, config.body_batch)
        checked += len(batch)
        yaw = yaws[batch[:, 0]]
        tx = floor_map.origin[0] + (batch[:, 2] + 0.5) * res
        tz = floor_map.origin[1] + (batch[:, 1] + 0.5) * res
        translation = np.stack([tx, np.zeros_like(tx), tz], axis=-1)[:, None, None]
        free = np.arange(len(batch))
        for frames in (joints[::_COARSE_STEP], joints):
            world = rotate_about_y(frames[None], yaw[free, None, None]) + translation[free]
            free = free[~_body_collides(world, floor_map, inside_room, config.body_clearance)]
            if not len(free):
                break
        else:
            k = free[0]
            return (float(yaw[k]), float(tx[k]), float(tz[k])), checked
    return None, checked
