"""Vectorised sampling of triangle meshes onto a top-down grid.

A mesh becomes (cell, height) samples: every cell centre that lies inside a triangle's xz
projection, with the triangle's height there, plus every vertex and points along long edges,
each marking the cells it touches. Edges make the coverage conservative for thin parts (panels,
legs, vertical faces) that contain no cell centre; a point on a cell border touches both cells,
which keeps the result symmetric under mirroring.
"""

from __future__ import annotations

import numpy as np

from loco3dfront.grid import Grid

_INSIDE_EPS = 1e-9
_RANGE_SLACK = 1e-6


def _ragged(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For counts (n,): (owner, local) with owner repeated counts[i] times, local = 0..counts[i]-1."""
    owner = np.repeat(np.arange(len(counts)), counts)
    starts = np.cumsum(counts) - counts
    return owner, np.arange(int(counts.sum())) - np.repeat(starts, counts)


def _min3(a: np.ndarray) -> np.ndarray:
    return np.minimum(np.minimum(a[:, 0], a[:, 1]), a[:, 2])  # faster than a.min(axis=1) for (T, 3)


def _max3(a: np.ndarray) -> np.ndarray:
    return np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2])


def _interior_samples(triangles: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row, col, y) of cell centres inside the triangles' xz projections."""
    rows, cols = grid.shape
    u_row, u_col = grid.continuous(triangles[:, :, [0, 2]])
    # Centre of cell j sits at continuous coordinate j + 0.5; the slack keeps centres on a
    # bounding-box border as candidates, the barycentric test decides them.
    c0 = np.maximum(np.ceil(_min3(u_col) - 0.5 - _RANGE_SLACK), 0).astype(np.int64)
    c1 = np.minimum(np.floor(_max3(u_col) - 0.5 + _RANGE_SLACK), cols - 1).astype(np.int64)
    r0 = np.maximum(np.ceil(_min3(u_row) - 0.5 - _RANGE_SLACK), 0).astype(np.int64)
    r1 = np.minimum(np.floor(_max3(u_row) - 0.5 + _RANGE_SLACK), rows - 1).astype(np.int64)
    x, y, z = triangles[:, :, 0], triangles[:, :, 1], triangles[:, :, 2]
    det = (x[:, 1] - x[:, 0]) * (z[:, 2] - z[:, 0]) - (x[:, 2] - x[:, 0]) * (z[:, 1] - z[:, 0])
    n_col = np.maximum(c1 - c0 + 1, 0)
    n_row = np.maximum(r1 - r0 + 1, 0)
    counts = np.where(np.abs(det) > 1e-14, n_col * n_row, 0)
    owner, local = _ragged(counts)
    row = r0[owner] + local // n_col[owner]
    col = c0[owner] + local % n_col[owner]
    px, pz = grid.col_centers()[col], grid.row_centers()[row]
    x, y, z, det = x[owner], y[owner], z[owner], det[owner]
    b1 = ((px - x[:, 0]) * (z[:, 2] - z[:, 0]) - (x[:, 2] - x[:, 0]) * (pz - z[:, 0])) / det
    b2 = ((x[:, 1] - x[:, 0]) * (pz - z[:, 0]) - (px - x[:, 0]) * (z[:, 1] - z[:, 0])) / det
    b0 = 1.0 - b1 - b2
    inside = (b0 >= -_INSIDE_EPS) & (b1 >= -_INSIDE_EPS) & (b2 >= -_INSIDE_EPS)
    height = b0 * y[:, 0] + b1 * y[:, 1] + b2 * y[:, 2]
    return row[inside], col[inside], height[inside]


def _edge_points(vertices: np.ndarray, faces: np.ndarray, triangles: np.ndarray, spacing: float) -> np.ndarray:
    """All used vertices plus interior points every <= `spacing` (xz) along edges longer than it."""
    start = triangles.reshape(-1, 3)
    end = triangles[:, [1, 2, 0]].reshape(-1, 3)
    length = np.hypot(end[:, 0] - start[:, 0], end[:, 2] - start[:, 2])
    segments = np.ceil(length / spacing).astype(np.int64)
    long_edges = np.flatnonzero(segments >= 2)
    owner, local = _ragged(segments[long_edges] - 1)
    edge = long_edges[owner]
    t = ((local + 1) / segments[edge])[:, None]
    inner = start[edge] + t * (end[edge] - start[edge])
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.ravel()] = True
    return np.concatenate([vertices[used], inner])


def _touched_cells(points: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row, col, y) of the cells each point touches (two or four when it lies on a border)."""
    # Centred coordinates are negated exactly by mirroring, so border ties resolve symmetrically.
    v_row, v_col = grid.centred(points[:, [0, 2]])
    half_rows, half_cols = grid.shape[0] // 2, grid.shape[1] // 2
    row_a, col_a = np.floor(v_row) + half_rows, np.floor(v_col) + half_cols
    row_b, col_b = np.ceil(v_row) - 1 + half_rows, np.ceil(v_col) - 1 + half_cols
    on_border = (row_a != row_b) | (col_a != col_b)
    rb, ca, cb, ra = row_b[on_border], col_a[on_border], col_b[on_border], row_a[on_border]
    yb = points[on_border, 1]
    row = np.concatenate([row_a, rb, ra, rb]).astype(np.int64)
    col = np.concatenate([col_a, ca, cb, cb]).astype(np.int64)
    height = np.concatenate([points[:, 1], yb, yb, yb])
    return row, col, height


def mesh_samples(vertices: np.ndarray, faces: np.ndarray, grid: Grid, edge_spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """(flat cell index, world y) samples of a triangle mesh on `grid`; cells off the grid are dropped.

    Args:
        vertices: (N, 3) world coordinates; faces: (M, 3) vertex indices.
        grid: the target grid.
        edge_spacing: the largest xz gap between samples along an edge (use < resolution).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    triangles = vertices[faces]
    inner = _interior_samples(triangles, grid)
    touched = _touched_cells(_edge_points(vertices, faces, triangles, edge_spacing), grid)
    row = np.concatenate([inner[0], touched[0]])
    col = np.concatenate([inner[1], touched[1]])
    height = np.concatenate([inner[2], touched[2]])
    keep = grid.contains(row, col)
    return row[keep] * grid.shape[1] + col[keep], height[keep]
