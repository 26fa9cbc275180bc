"""A top-down raster grid over the xz plane: rows follow +z, columns follow +x.

The grid is defined by its centre and has an even number of rows and columns, so that
mirroring (x -> -x) maps cell centres and cell borders onto each other bit-exactly: column j of
the mirrored grid is column W-1-j of the original, also for points that lie on a border.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Grid:
    """Cell (r, c) covers x in origin_x + [c, c+1)·res and z in origin_z + [r, r+1)·res."""

    center: tuple[float, float]
    shape: tuple[int, int]
    resolution: float

    def __post_init__(self) -> None:
        if self.shape[0] % 2 or self.shape[1] % 2 or min(self.shape) <= 0:
            raise ValueError(f"grid shape must be positive and even, got {self.shape}")

    @classmethod
    def covering(cls, bounds: tuple[float, float, float, float], resolution: float, margin: float) -> Grid:
        """The smallest grid centred on `bounds` (min_x, min_z, max_x, max_z) plus `margin` each side."""
        min_x, min_z, max_x, max_z = bounds
        cols = 2 * max(1, math.ceil((max_x - min_x + 2 * margin) / (2 * resolution) - 1e-9))
        rows = 2 * max(1, math.ceil((max_z - min_z + 2 * margin) / (2 * resolution) - 1e-9))
        return cls(((min_x + max_x) / 2.0, (min_z + max_z) / 2.0), (rows, cols), float(resolution))

    @property
    def origin(self) -> tuple[float, float]:
        """(x0, z0): the outer corner of cell (0, 0)."""
        rows, cols = self.shape
        return (self.center[0] - cols * self.resolution / 2.0, self.center[1] - rows * self.resolution / 2.0)

    def col_centers(self) -> np.ndarray:
        """x of every column's cell centres, (W,)."""
        cols = self.shape[1]
        return self.center[0] + (np.arange(cols) + 0.5 - cols / 2.0) * self.resolution

    def row_centers(self) -> np.ndarray:
        """z of every row's cell centres, (H,)."""
        rows = self.shape[0]
        return self.center[1] + (np.arange(rows) + 0.5 - rows / 2.0) * self.resolution

    def centred(self, xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) coordinates in cells relative to the grid centre (exactly negated by mirroring)."""
        xz = np.asarray(xz, dtype=np.float64)
        return (xz[..., 1] - self.center[1]) / self.resolution, (xz[..., 0] - self.center[0]) / self.resolution

    def continuous(self, xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (row, col) coordinates: cell (r, c) spans [r, r+1) x [c, c+1)."""
        xz = np.asarray(xz, dtype=np.float64)
        rows, cols = self.shape
        u_row = (xz[..., 1] - self.center[1]) / self.resolution + rows / 2.0
        u_col = (xz[..., 0] - self.center[0]) / self.resolution + cols / 2.0
        return u_row, u_col

    def cells(self, xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integer (row, col) of the cells containing the points (may lie outside the grid)."""
        v_row, v_col = self.centred(xz)
        rows, cols = self.shape
        return np.floor(v_row).astype(np.int64) + rows // 2, np.floor(v_col).astype(np.int64) + cols // 2

    def contains(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """Whether (row, col) index a cell of the grid."""
        rows, cols = self.shape
        return (row >= 0) & (row < rows) & (col >= 0) & (col < cols)

    def mirrored(self) -> Grid:
        """The grid of the mirrored room (x -> -x)."""
        return Grid((-self.center[0], self.center[1]), self.shape, self.resolution)
