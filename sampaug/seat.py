"""Where to sit on a seat, from its geometry alone: the seat surface and which side its back is.

A top-down height map of the placed mesh (open3d rays cast straight down on a fine xz grid,
in the chair's own axes) gives the seat as the largest flat level between `SEAT_HEIGHTS` and
the back as the tall part above it: each tall cell votes for the side of the seat it stands
on, weighted by how far it rises above the seat, and a side wins by its excess over the
opposite side (so a pair of arms cancels out). The model convention (3D-FUTURE seats face +z
in model space, the back at -z) only breaks ties; a seat with nothing tall above it (a stool,
a bench) has no back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
import trimesh
from scipy import ndimage

from motion.geometry import rotate_about_y
from sampaug.sdf import raycasting_scene

SEAT_HEIGHTS = (0.2, 1.0)  # metres above the floor a seat's top can have
LEVEL_TOLERANCE = 0.035  # metres: cells this close to the seat level are seat
TALL_ABOVE_SEAT = 0.12  # metres: cells rising this far above the seat are back or arms
MIN_SEAT_AREA = 0.06  # square metres
TIE_FRACTION = 0.25  # a side whose excess is below this fraction of the largest vote ties
# Sides in the chair's axes (x, z), in the order the convention prefers for the back.
SIDES = np.array([[0.0, -1.0], [0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]])


class NoSeatError(ValueError):
    """A mesh without a usable seat; the message says why."""


@dataclass(frozen=True)
class Seat:
    """A seat in world coordinates.

    Attributes:
        height: world y of the seat top.
        centre: world (x, z) of the seat surface's centroid.
        forward: world (x, z) unit direction away from the back, or None (no back).
        axes: world (x, z) of the chair's own +x and +z axes (2, 2).
        area: seat surface area (m²).
        cells: world (x, z) of the seat surface's cells (n, 2).
    """

    height: float
    centre: np.ndarray
    forward: np.ndarray | None
    axes: np.ndarray
    area: float
    cells: np.ndarray

    def edge(self, direction: np.ndarray) -> float:
        """How far (m) the seat surface reaches from its centre along a unit xz `direction`."""
        return float(((self.cells - self.centre) @ np.asarray(direction, float)).max())


def model_yaw(to_world: np.ndarray) -> float:
    """The rotation about +y of a model -> world matrix (scale removed)."""
    rotation = np.asarray(to_world, float)[:3, :3]
    return float(np.arctan2(rotation[0, 2], rotation[2, 2]))


def _height_map(mesh: trimesh.Trimesh, yaw: float, origin: np.ndarray, cell: float):
    """Top surface heights (H, W) above the floor in the chair's axes, their local xz centres."""
    local = mesh.vertices - origin
    local = rotate_about_y(local, -yaw)
    lo, hi = local.min(axis=0), local.max(axis=0)
    xs = np.arange(lo[0] + cell / 2, hi[0], cell)
    zs = np.arange(lo[2] + cell / 2, hi[2], cell)
    gx, gz = np.meshgrid(xs, zs)
    xz_local = np.stack([gx.ravel(), gz.ravel()], axis=-1)
    starts = rotate_about_y(np.stack([xz_local[:, 0], np.full(len(xz_local), hi[1] + 1.0), xz_local[:, 1]], -1), yaw)
    rays = np.concatenate([starts + origin, np.tile([0.0, -1.0, 0.0], (len(starts), 1))], -1)
    hit = raycasting_scene(mesh).cast_rays(o3d.core.Tensor(rays.astype(np.float32)))["t_hit"].numpy()
    height = (hi[1] + 1.0 - hit).reshape(gx.shape)  # relative to origin's y, -inf where nothing
    return np.where(np.isfinite(height), height, -np.inf), np.stack([gx, gz], axis=-1)


def find_seat(mesh: trimesh.Trimesh, to_world: np.ndarray, floor_y: float, cell: float = 0.02) -> Seat:
    """The seat of a placed seating mesh (world coordinates) standing on the floor at `floor_y`.

    Raises:
        NoSeatError: no flat level of at least `MIN_SEAT_AREA` between `SEAT_HEIGHTS`.
    """
    yaw = model_yaw(to_world)
    origin = np.array([np.asarray(to_world, float)[0, 3], floor_y, np.asarray(to_world, float)[2, 3]])
    height, local_xz = _height_map(mesh, yaw, origin, cell)
    candidates = height[(height >= SEAT_HEIGHTS[0]) & (height <= SEAT_HEIGHTS[1])]
    if candidates.size * cell * cell < MIN_SEAT_AREA:
        raise NoSeatError(f"no surface between {SEAT_HEIGHTS[0]} and {SEAT_HEIGHTS[1]} m above the floor to sit on")
    counts, edges = np.histogram(candidates, bins=np.arange(SEAT_HEIGHTS[0], SEAT_HEIGHTS[1] + 0.02, 0.02))
    level = float(candidates[np.abs(candidates - edges[np.argmax(counts)] - 0.01) <= LEVEL_TOLERANCE].mean())
    labels, count = ndimage.label(np.abs(height - level) <= LEVEL_TOLERANCE)
    if count == 0:
        raise NoSeatError("no flat seat surface")
    sizes = ndimage.sum(np.ones_like(labels), labels, index=np.arange(1, count + 1))
    seat = labels == 1 + int(np.argmax(sizes))
    area = float(seat.sum()) * cell * cell
    if area < MIN_SEAT_AREA:
        raise NoSeatError(f"the largest flat level ({level:.2f} m) has only {area:.3f} m², below {MIN_SEAT_AREA}")
    seat_xz = local_xz[seat]
    centre = seat_xz.mean(axis=0)
    half = np.maximum(np.abs(seat_xz - centre).max(axis=0), cell)
    back = _back_side(height, local_xz, level, centre, half)
    to_world_xz = lambda v: rotate_about_y(np.array([v[0], 0.0, v[1]]), yaw)[[0, 2]]  # noqa: E731
    world_cells = rotate_about_y(np.stack([seat_xz[:, 0], np.zeros(len(seat_xz)), seat_xz[:, 1]], -1), yaw)[:, [0, 2]]
    return Seat(
        height=floor_y + level,
        centre=to_world_xz(centre) + origin[[0, 2]],
        forward=None if back is None else to_world_xz(-back),
        axes=np.stack([to_world_xz(np.array([1.0, 0.0])), to_world_xz(np.array([0.0, 1.0]))]),
        area=area,
        cells=world_cells + origin[[0, 2]],
    )


def _back_side(height: np.ndarray, local_xz: np.ndarray, level: float, centre: np.ndarray,
               half: np.ndarray) -> np.ndarray | None:
    """The chair-axes unit direction from the seat to its back, or None."""
    tall = height > level + TALL_ABOVE_SEAT
    if not tall.any():
        return None
    offset = (local_xz[tall] - centre) / half
    rise = height[tall] - level
    votes = np.array([(rise * ((offset @ side) >= np.abs(offset @ side[::-1]))).sum() for side in SIDES])
    excess = votes - votes[[1, 0, 3, 2]]
    best = int(np.argmax(excess))
    if excess[best] <= 0:
        return None
    if excess[best] < TIE_FRACTION * votes.max() and excess[0] >= 0:
        best = 0
    return SIDES[best]
