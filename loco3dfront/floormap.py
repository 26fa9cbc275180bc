"""Top-down floor maps of rooms: walkable floor, 2-D signed distance, 2.5-D obstacle heights.

Axes: row r follows +z, column c follows +x; cell (r, c) covers
x in [x0 + c·res, x0 + (c+1)·res), z in [z0 + r·res, z0 + (r+1)·res) with (x0, z0) = `origin`.
A cell is *floor* when its centre lies inside the room's floor polygon, and *walkable* when it
is floor and no furniture that blocks walking touches it within the height band
[`block_min_height`, `block_max_height`] above the floor (from the meshes' triangles, see
`loco3dfront.raster`; ceiling lamps and rugs never block).

Signed distance (metres), sampled at cell centres: positive in walkable cells (distance to the
nearest non-walkable cell centre minus half a cell), negative in non-walkable cells (minus the
distance to the nearest walkable cell centre, plus half a cell), so that bilinear interpolation
crosses zero on the border between the two. Outside the grid counts as non-walkable. Note the
paper's guidance loss uses the opposite sign (positive outside walkable space): negate it there.

Heights (metres above the floor) per cell: `height_min`/`height_max` are the lowest/highest
occupied height of any obstacle (furniture other than floor coverings, and walls); cells with
nothing hold +inf / -inf, so `height_min < top and height_max > bottom` tests an overlap.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import numpy as np
import shapely
from scipy import ndimage

from loco3dfront.grid import Grid
from loco3dfront.meshes import MeshLoadError
from loco3dfront.raster import mesh_samples
from loco3dfront.scene import Room


@dataclass(frozen=True)
class RoomRasterConfig:
    """Floor-map rasterisation settings.

    Args:
        resolution: cell size in metres.
        margin: extra border around the floor's bounding box, metres.
        block_min_height, block_max_height: the band above the floor in which furniture
            blocks a standing person (below: floor-level things one steps over).
        edge_spacing_cells: sample spacing along mesh edges, in cells.
        walls_in_heights: whether wall meshes enter the 2.5-D height maps.
    """

    resolution: float = 0.05
    margin: float = 0.25
    block_min_height: float = 0.02
    block_max_height: float = 1.9
    edge_spacing_cells: float = 0.5
    walls_in_heights: bool = True

    def __post_init__(self) -> None:
        if self.resolution <= 0 or self.margin < 0 or self.edge_spacing_cells <= 0:
            raise ValueError(f"bad RoomRasterConfig {self}")
        if self.block_min_height >= self.block_max_height:
            raise ValueError("block_min_height must be below block_max_height")


def signed_distance(walkable: np.ndarray, resolution: float) -> np.ndarray:
    """The signed distance (see module doc) of a walkable mask, float32 metres."""
    padded = np.pad(walkable, 1, constant_values=False)
    inside = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
    if walkable.any():
        outside = ndimage.distance_transform_edt(~padded)[1:-1, 1:-1]
    else:
        outside = np.full(walkable.shape, np.inf)
    half = 0.5
    distance = np.where(walkable, inside - half, -(outside - half)) * resolution
    return distance.astype(np.float32)


@dataclass(frozen=True, eq=False)
class FloorMap:
    """A room's rasterised floor (see the module docstring for axes, signs and units)."""

    room_id: str
    grid: Grid
    floor: np.ndarray
    walkable: np.ndarray
    signed_distance: np.ndarray
    height_min: np.ndarray
    height_max: np.ndarray
    mirrored: bool = False

    @property
    def origin(self) -> tuple[float, float]:
        """(x0, z0) of cell (0, 0)'s outer corner."""
        return self.grid.origin

    @property
    def resolution(self) -> float:
        """Cell size in metres."""
        return self.grid.resolution

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) = (rows along z, columns along x)."""
        return self.grid.shape

    def world_to_cell(self, xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integer (row, col) of the cells holding points (N, 2) of (x, z); may fall off the grid."""
        return self.grid.cells(xz)

    def is_walkable(self, xz: np.ndarray) -> np.ndarray:
        """(N,) bool: whether each (x, z) lies in a walkable cell (False off the grid)."""
        return self._cells_of(self.walkable, xz)

    def is_floor(self, xz: np.ndarray) -> np.ndarray:
        """(N,) bool: whether each (x, z) lies on the room's floor, furniture or not (False off the grid)."""
        return self._cells_of(self.floor, xz)

    def _cells_of(self, mask: np.ndarray, xz: np.ndarray) -> np.ndarray:
        row, col = self.grid.cells(np.atleast_2d(xz))
        inside = self.grid.contains(row, col)
        result = np.zeros(row.shape, dtype=bool)
        result[inside] = mask[row[inside], col[inside]]
        return result

    def sample_signed_distance(self, xz: np.ndarray) -> np.ndarray:
        """(N,) float: bilinear signed distance at (x, z) points; off the grid, the border value."""
        u_row, u_col = self.grid.continuous(np.atleast_2d(xz))
        return ndimage.map_coordinates(
            self.signed_distance.astype(np.float64), [u_row - 0.5, u_col - 0.5], order=1, mode="nearest"
        )

    def mirrored_map(self) -> FloorMap:
        """The map of the room with x negated (equal to rasterising the mirrored room)."""
        flip = lambda a: np.ascontiguousarray(a[:, ::-1])  # noqa: E731
        return replace(
            self,
            grid=self.grid.mirrored(),
            floor=flip(self.floor),
            walkable=flip(self.walkable),
            signed_distance=flip(self.signed_distance),
            height_min=flip(self.height_min),
            height_max=flip(self.height_max),
            mirrored=not self.mirrored,
        )


def _floor_mask(room: Room, grid: Grid) -> np.ndarray:
    xs, zs = np.meshgrid(grid.col_centers(), grid.row_centers())
    return shapely.contains_xy(room.floor, xs, zs)


def rasterize_room(room: Room, config: RoomRasterConfig = RoomRasterConfig()) -> FloorMap:
    """Rasterise a room's floor, blocking footprints and obstacle heights. Raises MeshLoadError."""
    grid = Grid.covering(room.floor.bounds, config.resolution, config.margin)
    cells = grid.shape[0] * grid.shape[1]
    spacing = config.edge_spacing_cells * config.resolution
    blocked = np.zeros(cells, dtype=bool)
    height_min = np.full(cells, np.inf)
    height_max = np.full(cells, -np.inf)
    lo, hi = config.block_min_height, config.block_max_height

    def add_heights(index: np.ndarray, height: np.ndarray) -> None:
        np.minimum.at(height_min, index, height)
        np.maximum.at(height_max, index, height)

    for item in room.furniture:
        if not item.is_obstacle:
            continue
        mesh = item.mesh()
        index, height = mesh_samples(mesh.vertices, mesh.faces, grid, spacing)
        height = height - room.floor_height
        add_heights(index, height)
        if item.blocks_walking:
            # A cell is blocked when this item occupies some height in [lo, hi]: a sample in
            # the band, or samples both below and above it (e.g. a vertical wardrobe side).
            blocked[index[(height >= lo) & (height <= hi)]] = True
            below = np.zeros(cells, dtype=bool)
            below[index[height < lo]] = True
            above = np.zeros(cells, dtype=bool)
            above[index[height > hi]] = True
            blocked |= below & above
    if config.walls_in_heights:
        for wall in room.walls:
            index, height = mesh_samples(wall.vertices, wall.faces, grid, spacing)
            add_heights(index, height - room.floor_height)

    shape = grid.shape
    floor = _floor_mask(room, grid)
    walkable = floor & ~blocked.reshape(shape)
    return FloorMap(
        room_id=room.room_id,
        grid=grid,
        floor=floor,
        walkable=walkable,
        signed_distance=signed_distance(walkable, config.resolution),
        height_min=height_min.reshape(shape).astype(np.float32),
        height_max=height_max.reshape(shape).astype(np.float32),
        mirrored=room.mirrored,
    )


def rasterize_rooms(
    rooms: Iterable[Room], config: RoomRasterConfig, skips: Counter[str], details: list[tuple[str, str]] | None = None
) -> Iterator[tuple[Room, FloorMap]]:
    """Rasterise rooms, counting (not raising) rooms whose model meshes fail to load as `bad_model_mesh`."""
    for room in rooms:
        try:
            floor_map = rasterize_room(room, config)
        except MeshLoadError as error:
            skips["bad_model_mesh"] += 1
            if details is not None:
                details.append((room.room_id, f"bad_model_mesh: {error}"))
            continue
        yield room, floor_map
