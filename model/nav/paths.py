"""Walking paths on a room's walkable grid: shortest routes with a clearance margin
(scikit-image's minimum-cost path), user-drawn paths from CSV, resampling to frames at a
walking speed read from the text, and the reachable cells of a start.

Grids follow the floor maps (`loco3dfront.floormap`): rows along +z, columns along +x, cell
(r, c) centred at origin + ((c + 0.5) res, (r + 0.5) res).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy import ndimage
from skimage.graph import route_through_array

from motion.geometry import rounded

FPS = 20
# Walking speeds (m/s) by the words of the text; the first match wins.
SPEEDS = ((r"\b(run|runs|running|jog|jogs|jogging|quickly|fast|hurr\w*)\b", 1.6),
          (r"\b(slow|slowly|stroll\w*|leisurely|carefully)\b", 0.7))
DEFAULT_SPEED = 1.1


class PathError(ValueError):
    """A path that cannot be used; the message says why (and names the file)."""


@dataclass(frozen=True)
class WalkGrid:
    """A walkable mask (H, W) bool with its placement and the clearance (m) of each cell to the
    nearest blocked cell (outside the grid counts as blocked)."""

    walkable: np.ndarray
    resolution: float
    origin_x: float
    origin_z: float

    @cached_property
    def clearance(self) -> np.ndarray:
        """(H, W) metres from each cell centre to the nearest blocked cell centre (0 if blocked)."""
        padded = np.pad(self.walkable, 1, constant_values=False)
        return ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * self.resolution

    def cell(self, xz: np.ndarray) -> tuple[int, int]:
        """(row, col) of the cell holding world (x, z)."""
        return (int(np.floor((xz[1] - self.origin_z) / self.resolution)),
                int(np.floor((xz[0] - self.origin_x) / self.resolution)))

    def centre(self, cells: np.ndarray) -> np.ndarray:
        """World xz (n, 2) of cell centres (n, 2) of (row, col)."""
        cells = np.asarray(cells, dtype=np.float64)
        return np.stack([self.origin_x + (cells[:, 1] + 0.5) * self.resolution,
                         self.origin_z + (cells[:, 0] + 0.5) * self.resolution], axis=-1)

    def free(self, xz: np.ndarray, margin: float = 0.0) -> bool:
        """Whether world (x, z) lies in a walkable cell at least `margin` (m) from any blocked one."""
        row, col = self.cell(np.asarray(xz, dtype=np.float64))
        inside = 0 <= row < self.walkable.shape[0] and 0 <= col < self.walkable.shape[1]
        return bool(inside and self.walkable[row, col] and self.clearance[row, col] >= margin)

    def reachable(self, xz: np.ndarray) -> np.ndarray:
        """(H, W) bool: the walkable cells connected (8-neighbourhood) to the cell of `xz`."""
        row, col = self.cell(np.asarray(xz, dtype=np.float64))
        return self._components == self._components[row, col] if self.free(xz) else np.zeros_like(self.walkable)

    @cached_property
    def _components(self) -> np.ndarray:
        return ndimage.label(self.walkable, structure=np.ones((3, 3)))[0]


def shortest_path(grid: WalkGrid, start: np.ndarray, goal: np.ndarray, margin: float = 0.25,
                  penalty: float = 20.0) -> np.ndarray:
    """World xz (n, 2) of a shortest route from `start` to `goal` through walkable cells.

    Cells closer than `margin` (m) to an obstacle cost up to `1 + penalty` times more, so the
    route keeps its distance where the room allows and still squeezes through narrow passages;
    blocked cells are impassable. The first and last points are `start` and `goal`.
    """
    for name, point in (("start", start), ("goal", goal)):
        if not grid.free(point):
            raise PathError(f"the {name} {rounded(point, 3)} is not on the walkable floor")
    if not grid.reachable(start)[grid.cell(goal)]:
        raise PathError(f"no walkable route from {rounded(start, 3)} to {rounded(goal, 3)}")
    clearance = grid.clearance
    cost = np.where(grid.walkable, 1.0 + penalty * np.clip(1.0 - clearance / margin, 0.0, 1.0), np.inf)
    cells, _ = route_through_array(cost, grid.cell(start), grid.cell(goal), fully_connected=True, geometric=True)
    points = grid.centre(np.asarray(cells))
    return np.concatenate([np.asarray(start, float)[None], points[1:-1], np.asarray(goal, float)[None]])


def walking_speed(text: str) -> float:
    """Metres per second a text asks for ("walk slowly": 0.7, "run": 1.6, else 1.1)."""
    for pattern, speed in SPEEDS:
        if re.search(pattern, text.lower()):
            return speed
    return DEFAULT_SPEED


def path_length(points: np.ndarray) -> float:
    """Length (m) of a polyline (n, 2)."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=-1).sum())


def resample_path(points: np.ndarray, num_frames: int) -> np.ndarray:
    """(num_frames, 2) points at equal arc-length steps along a polyline (n >= 2, 2)."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=-1))])
    at = np.linspace(0.0, arc[-1], num_frames)
    return np.stack([np.interp(at, arc, points[:, 0]), np.interp(at, arc, points[:, 1])], axis=-1)


def frames_for(points: np.ndarray, speed: float, max_frames: int) -> int:
    """Frames (20 fps) to walk a polyline at `speed`, within [2, max_frames]."""
    return int(np.clip(round(path_length(points) / speed * FPS) + 1, 2, max_frames))


def read_path_csv(path: Path) -> np.ndarray:
    """World xz (n, 2) of a user path: a CSV of `x,z` rows (a header row is allowed).

    Raises:
        PathError: unreadable, not two columns, non-finite values or fewer than 2 points.
    """
    try:
        rows = [line.split(",") for line in Path(path).read_text().splitlines() if line.strip()]
    except OSError as error:
        raise PathError(f"{path}: cannot read the path ({error.strerror})") from None
    if rows and not _numeric(rows[0]):
        rows = rows[1:]
    if any(len(r) != 2 or not _numeric(r) for r in rows):
        raise PathError(f"{path}: every row of a path must be two numbers x,z")
    points = np.array(rows, dtype=np.float64).reshape(-1, 2)
    if not np.isfinite(points).all():
        raise PathError(f"{path}: the path holds NaN or infinite coordinates")
    if len(points) < 2:
        raise PathError(f"{path}: a path needs at least 2 points, got {len(points)}")
    return points


def _numeric(row: list[str]) -> bool:
    try:
        [float(v) for v in row]
    except ValueError:
        return False
    return True
