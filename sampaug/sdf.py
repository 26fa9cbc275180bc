"""Signed distance of chairs: exact (open3d) and precomputed on a grid, sampled in torch.

Sign convention: negative inside the chair, positive outside. The grid stores, per node, the
signed distance and its spatial gradient (model space); `GridSDFBatch` samples them trilinearly
with `torch.nn.functional.grid_sample`, so sampling is differentiable in the query points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
import torch
import trimesh


def raycasting_scene(mesh: trimesh.Trimesh) -> o3d.t.geometry.RaycastingScene:
    """An open3d RaycastingScene holding `mesh`."""
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)),
    )
    return scene


def exact_signed_distance(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Signed distance (negative inside) from `points` (..., 3) to a watertight `mesh`."""
    points = np.asarray(points, dtype=np.float32)
    query = o3d.core.Tensor(points.reshape(-1, 3))
    distances = raycasting_scene(mesh).compute_signed_distance(query).numpy()
    return distances.reshape(points.shape[:-1]).astype(np.float64)


@dataclass(frozen=True)
class ChairSDF:
    """A chair's signed distance on a regular grid in its model space.

    `values[0, i, j, k]` is the signed distance at node `lower + (i, j, k) * spacing`;
    `values[1:4]` is its gradient (x, y, z).
    """

    model_id: str
    values: np.ndarray  # (4, n, n, n) float32
    lower: np.ndarray  # (3,)
    upper: np.ndarray  # (3,)

    @property
    def spacing(self) -> np.ndarray:
        """Node spacing per axis (metres)."""
        return (self.upper - self.lower) / (np.asarray(self.values.shape[1:]) - 1)


def compute_chair_sdf(
    mesh: trimesh.Trimesh, model_id: str, resolution: int = 64, padding: float = 0.1
) -> ChairSDF:
    """Sample the exact signed distance of `mesh` on a `resolution`^3 grid over its padded bounds."""
    lower = mesh.bounds[0] - padding
    upper = mesh.bounds[1] + padding
    axes = [np.linspace(lower[d], upper[d], resolution) for d in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    distance = exact_signed_distance(mesh, nodes)
    gradient = np.gradient(distance, *(axis[1] - axis[0] for axis in axes))
    values = np.stack([distance, *gradient]).astype(np.float32)
    return ChairSDF(model_id, values, lower.astype(np.float64), upper.astype(np.float64))


@dataclass(frozen=True)
class GridSDFBatch:
    """Several chairs' grids stacked for batched trilinear sampling (all of one resolution)."""

    model_ids: list[str]
    volumes: torch.Tensor  # (C, 4, n, n, n)
    lower: torch.Tensor  # (C, 3)
    upper: torch.Tensor  # (C, 3)

    @classmethod
    def from_chairs(cls, chairs: list[ChairSDF], dtype: torch.dtype = torch.float32) -> GridSDFBatch:
        """Stack `chairs`; their grids must have one shape."""
        shapes = {c.values.shape for c in chairs}
        if len(shapes) != 1:
            raise ValueError(f"chair SDF grids differ in shape: {sorted(shapes)}")
        return cls(
            [c.model_id for c in chairs],
            torch.as_tensor(np.stack([c.values for c in chairs]), dtype=dtype),
            torch.as_tensor(np.stack([c.lower for c in chairs]), dtype=dtype),
            torch.as_tensor(np.stack([c.upper for c in chairs]), dtype=dtype),
        )

    def to(self, device: torch.device | str) -> GridSDFBatch:
        """The same grids on `device`."""
        return GridSDFBatch(self.model_ids, self.volumes.to(device), self.lower.to(device), self.upper.to(device))

    def subset(self, index: list[int]) -> GridSDFBatch:
        """The batch of the chairs at `index`."""
        return GridSDFBatch([self.model_ids[i] for i in index], self.volumes[index],
                            self.lower[index], self.upper[index])

    def sample(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Signed distance and gradient at model-space `points` (C, M, 3) of each of the C chairs.

        Outside the grid the value at the nearest grid point plus the distance to the grid box is
        returned, which is positive and grows away from the chair like the true distance.

        Returns:
            (C, M) signed distances and (C, M, 3) gradients.
        """
        lower, upper = self.lower[:, None, :], self.upper[:, None, :]
        clamped = torch.maximum(torch.minimum(points, upper), lower)
        normalised = 2.0 * (clamped - lower) / (upper - lower) - 1.0
        # grid_sample indexes (W, H, D) with (x, y, z); our volumes are (x, y, z) = (D, H, W).
        grid = normalised.flip(-1)[:, :, None, None, :]
        sampled = torch.nn.functional.grid_sample(
            self.volumes, grid, mode="bilinear", padding_mode="border", align_corners=True
        )[:, :, :, 0, 0]
        # Not torch.linalg.vector_norm: very slow on CPU here; the epsilon keeps the gradient finite.
        gap = points - clamped
        outside = torch.sqrt((gap * gap).sum(-1) + 1e-12) - 1e-6
        return sampled[:, 0] + outside, sampled[:, 1:].transpose(1, 2)
