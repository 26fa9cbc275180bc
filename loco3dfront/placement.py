"""Collision-free placement of a canonical locomotion clip into a room's floor map.

Candidates are every floor-map cell centre as the canonical origin, times `num_yaws` yaw angles.
The foot test for all translations of one yaw is an FFT correlation of the unsafe-cell mask with
the clip's foot-cell kernel (a translation is valid when no foot cell of any frame lands on an
unsafe cell), done for a batch of yaws at once; the survivors are then checked whole-body against
the 2.5-D obstacle map in vectorised batches, in a seeded random order, and the first valid one
is the placement. Yaw batches are visited in a seeded random order and the search stops at the
first batch that yields a placement, so easy rooms cost one batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sp_fft

from motion.geometry import rigid_transform, rotate_about_y
from motion.skeleton import FOOT_JOINTS, NUM_JOINTS

_BODY_JOINTS = np.array([j for j in range(NUM_JOINTS) if j not in FOOT_JOINTS])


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
    """No valid candidate in this room."""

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


def _foot_offsets(feet: np.ndarray, yaw: float, resolution: float) -> np.ndarray:
    """Unique integer (row, col) offsets of the rotated foot points (M, 3) from the origin cell."""
    rotated = rotate_about_y(feet, yaw)
    # A point at offset q from a cell centre lies in the cell floor(q / res + 0.5) away.
    offsets = np.floor(rotated[:, [2, 0]] / resolution + 0.5).astype(np.int64)
    return np.unique(offsets, axis=0)


def foot_valid_translations(unsafe: np.ndarray, offsets: list[np.ndarray] | np.ndarray) -> np.ndarray:
    """Origin cells for which no offset lands on an unsafe or outside cell.

    Args:
        unsafe: (H, W) float32, 1 on unsafe cells.
        offsets: one (K, 2) integer (row, col) offset array, or a list of them (one per yaw).

    Returns:
        (H, W) bool for one offset array, (B, H, W) for a list. One FFT convolution for the
        batch (map spectrum once, kernels batched in a common box); off-grid cells are unsafe, so
        an origin is only valid where its own kernel box lies inside the grid.
    """
    single = isinstance(offsets, np.ndarray)
    batch = [offsets] if single else offsets
    height, width = unsafe.shape
    valid = np.zeros((len(batch), height, width), dtype=bool)
    fits = [np.all(o.max(axis=0) - o.min(axis=0) < (height, width)) for o in batch]
    if not any(fits):
        return valid[0] if single else valid
    lo = np.min([o.min(axis=0) for o in batch], axis=0)
    hi = np.max([o.max(axis=0) for o in batch], axis=0)
    kh, kw = hi[0] - lo[0] + 1, hi[1] - lo[1] + 1
    # Correlation = convolution with the flipped kernel.
    kernels = np.zeros((len(batch), kh, kw), dtype=np.float32)
    for k, o in enumerate(batch):
        kernels[k, hi[0] - o[:, 0], hi[1] - o[:, 1]] = 1.0
    shape = (sp_fft.next_fast_len(height + kh - 1, real=True),
             sp_fft.next_fast_len(width + kw - 1, real=True))
    spectrum = sp_fft.rfft2(unsafe, shape) * sp_fft.rfft2(kernels, shape, axes=(-2, -1))
    full = sp_fft.irfft2(spectrum, shape, axes=(-2, -1))
    # Full-convolution index of origin (r, c) is (r + hi_r, c + hi_c); clipped indices only
    # occur outside each kernel's in-grid origin box, which is masked below.
    rows = np.clip(np.arange(height) + hi[0], 0, shape[0] - 1)
    cols = np.clip(np.arange(width) + hi[1], 0, shape[1] - 1)
    hits = full[:, rows][:, :, cols]
    for k, o in enumerate(batch):
        if fits[k]:
            (r0, c0), (r1, c1) = -o.min(axis=0), (height, width) - o.max(axis=0)
            valid[k, r0:r1, c0:c1] = hits[k, r0:r1, c0:c1] < 0.5
    return valid[0] if single else valid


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
    unsafe = (floor_map.signed_distance < threshold).astype(np.float32)
    inside_room = floor_map.floor
    height, width = unsafe.shape
    feet = joints[:, FOOT_JOINTS].reshape(-1, 3)
    step = 2 * np.pi / config.num_yaws
    yaws = rng.uniform(0.0, step) + np.arange(config.num_yaws) * step
    # Batches of neighbouring yaws share a tight kernel box; batches are visited in random order.
    batches = [yaws[k : k + config.yaw_batch] for k in range(0, config.num_yaws, config.yaw_batch)]
    evaluated = checked = 0
    any_foot = False
    for b in rng.permutation(len(batches)):
        batch_yaws = batches[b]
        valid = foot_valid_translations(unsafe, [_foot_offsets(feet, y, res) for y in batch_yaws])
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
    body is free, checking at most `budget`; with the number of candidates checked."""
    res = floor_map.resolution
    order = rng.permutation(len(candidates))[: max(0, budget)]
    checked = 0
    for start in range(0, len(order), config.body_batch):
        batch = candidates[order[start : start + config.body_batch]]
        yaw = yaws[batch[:, 0]]
        tx = floor_map.origin[0] + (batch[:, 2] + 0.5) * res
        tz = floor_map.origin[1] + (batch[:, 1] + 0.5) * res
        translation = np.stack([tx, np.zeros_like(tx), tz], axis=-1)[:, None, None]
        world = rotate_about_y(joints[None], yaw[:, None, None]) + translation
        collides = _body_collides(world, floor_map, inside_room, config.body_clearance)
        checked += len(batch)
        free = np.flatnonzero(~collides)
        if len(free):
            k = free[0]
            return (float(yaw[k]), float(tx[k]), float(tz[k])), checked
    return None, checked
