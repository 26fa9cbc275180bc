"""Collision-free placement of a canonical locomotion clip into a room's floor map.

Candidates are every floor-map cell centre as the canonical origin, times `num_yaws` yaw angles.
The foot test for all translations of one yaw is one FFT correlation of the unsafe-cell mask with
the clip's foot-cell kernel (a translation is valid when no foot cell of any frame lands on an
unsafe cell); the survivors are then checked whole-body against the 2.5-D obstacle map in
vectorised batches, in a seeded random order, and the first valid one is the placement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from motion.skeleton import FOOT_JOINTS, NUM_JOINTS

_BODY_JOINTS = np.array([j for j in range(NUM_JOINTS) if j not in FOOT_JOINTS])


@dataclass(frozen=True)
class PlacementConfig:
    """Placement rules (defaults: the official Loco-3D-FRONT margin of 5 cm for the feet)."""

    num_yaws: int = 36
    foot_margin: float = 0.05
    body_clearance: float = 0.02
    max_body_checks: int = 512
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


def yaw_rotation(yaw: float) -> np.ndarray:
    """3x3 rotation about +y by `yaw` radians (right-handed)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def canonical_to_world_matrix(yaw: float, tx: float, tz: float) -> np.ndarray:
    """Row-major 4x4 float64: rotation about +y by `yaw`, then translation (tx, 0, tz)."""
    m = np.eye(4)
    m[:3, :3] = yaw_rotation(yaw)
    m[0, 3], m[2, 3] = tx, tz
    return m


def apply_transform(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 row-major transform to points (..., 3)."""
    return points @ matrix[:3, :3].T + matrix[:3, 3]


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


def _foot_offsets(foot_xz: np.ndarray, yaw: float, resolution: float) -> np.ndarray:
    """Unique integer (row, col) offsets of the rotated foot points from the origin cell."""
    c, s = np.cos(yaw), np.sin(yaw)
    x = c * foot_xz[:, 0] + s * foot_xz[:, 1]
    z = -s * foot_xz[:, 0] + c * foot_xz[:, 1]
    # A point at offset q from a cell centre lies in the cell floor(q / res + 0.5) away.
    offsets = np.floor(np.stack([z, x], axis=1) / resolution + 0.5).astype(np.int64)
    return np.unique(offsets, axis=0)


def foot_valid_translations(unsafe: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Boolean (H, W): origin cells for which no offset lands on an unsafe or outside cell."""
    height, width = unsafe.shape
    lo, hi = offsets.min(axis=0), offsets.max(axis=0)
    pad_top, pad_left = max(0, -lo[0]), max(0, -lo[1])
    pad_bottom, pad_right = max(0, hi[0]), max(0, hi[1])
    padded = np.pad(unsafe, ((pad_top, pad_bottom), (pad_left, pad_right)), constant_values=1.0)
    kernel = np.zeros((hi[0] - lo[0] + 1, hi[1] - lo[1] + 1), dtype=np.float32)
    kernel[offsets[:, 0] - lo[0], offsets[:, 1] - lo[1]] = 1.0
    hits = signal.correlate(padded, kernel, mode="valid", method="fft")
    r0, c0 = pad_top + lo[0], pad_left + lo[1]
    return hits[r0 : r0 + height, c0 : c0 + width] < 0.5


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
    foot_xz = joints[:, FOOT_JOINTS][..., [0, 2]].reshape(-1, 2)
    yaws = rng.uniform(0.0, 2 * np.pi / config.num_yaws) + np.arange(config.num_yaws) * (
        2 * np.pi / config.num_yaws
    )
    valid = np.stack([foot_valid_translations(unsafe, _foot_offsets(foot_xz, y, res)) for y in yaws])
    evaluated = int(valid.size)
    candidates = np.argwhere(valid)
    if len(candidates) == 0:
        return PlacementFailure("no_foot_placement", evaluated, 0)
    order = rng.permutation(len(candidates))[: config.max_body_checks]
    checked = 0
    for start in range(0, len(order), config.body_batch):
        batch = candidates[order[start : start + config.body_batch]]
        yaw = yaws[batch[:, 0]]
        tx = floor_map.origin[0] + (batch[:, 2] + 0.5) * res
        tz = floor_map.origin[1] + (batch[:, 1] + 0.5) * res
        c, s = np.cos(yaw)[:, None, None], np.sin(yaw)[:, None, None]
        x, y, z = joints[None, ..., 0], joints[None, ..., 1], joints[None, ..., 2]
        world = np.stack(
            [c * x + s * z + tx[:, None, None], np.broadcast_to(y, (len(batch),) + y.shape[1:]),
             -s * x + c * z + tz[:, None, None]],
            axis=-1,
        )
        collides = _body_collides(world, floor_map, inside_room, config.body_clearance)
        checked += len(batch)
        free = np.flatnonzero(~collides)
        if len(free):
            k = free[0]
            matrix = canonical_to_world_matrix(float(yaw[k]), float(tx[k]), float(tz[k]))
            return Placement(float(yaw[k]), (float(tx[k]), float(tz[k])), matrix, evaluated, checked)
    return PlacementFailure("body_collision", evaluated, checked)
