"""Signed distance of chairs: exact (open3d) and precomputed on a grid, sampled in torch.

Sign convention: negative inside the chair, positive outside. The grid stores, per node, the
signed distance and its spatial gradient (model space); `GridSDFBatch` samples them trilinearly
with `torch.nn.functional.grid_sample`, so sampling is differentiable in the query points (and
runs on any device: the training loss). Trilinear sampling flattens the distance inside thin
parts: on a SAMP test chair a point 3.1 cm deep reads 1.9 cm at 48^3 and 2.4 cm at 96^3.
`MeshSDFBatch` queries the mesh itself (open3d, CPU), exact and differentiable through the
closest surface point: the test-time guidance, whose penetrations are counted beyond 3 cm.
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


def _unit(vectors: np.ndarray) -> np.ndarray:
    """`vectors` (..., 3) scaled to unit length (zero stays zero)."""
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return vectors / np.maximum(length, 1e-12)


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


@dataclass(frozen=True)
class DistanceGrid:
    """A chair's exact signed distance on the nodes of its padded bounds' grid: what `ChairSDF`
    is made of, in a quarter of its bytes. The distance is kept as float32 when that is exact
    (open3d computes it in float32), else float64; the gradient is taken in float64 either way."""

    distance: np.ndarray  # (n, n, n) float32 or float64
    lower: np.ndarray  # (3,) float64
    upper: np.ndarray  # (3,) float64
    steps: tuple[float, float, float]  # node spacing per axis, as the gradient takes it

    def sdf(self, model_id: str) -> ChairSDF:
        """The `ChairSDF` of this grid (its gradient computed now)."""
        distance = self.distance.astype(np.float64)
        gradient = np.gradient(distance, *self.steps)
        values = np.stack([distance, *gradient]).astype(np.float32)
        return ChairSDF(model_id, values, self.lower, self.upper)


def distance_grid(mesh: trimesh.Trimesh, resolution: int = 64, padding: float = 0.1) -> DistanceGrid:
    """The exact signed distance of `mesh` on a `resolution`^3 grid over its padded bounds."""
    lower = mesh.bounds[0] - padding
    upper = mesh.bounds[1] + padding
    axes = [np.linspace(lower[d], upper[d], resolution) for d in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    steps = tuple(axis[1] - axis[0] for axis in axes)
    distance = exact_signed_distance(mesh, nodes)
    compact = distance.astype(np.float32)
    if np.array_equal(compact, distance):
        distance = compact
    return DistanceGrid(distance, lower.astype(np.float64), upper.astype(np.float64), steps)


def compute_chair_sdf(
    mesh: trimesh.Trimesh, model_id: str, resolution: int = 64, padding: float = 0.1
) -> ChairSDF:
    """Sample the exact signed distance of `mesh` on a `resolution`^3 grid over its padded bounds."""
    return distance_grid(mesh, resolution, padding).sdf(model_id)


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

    @property
    def dtype(self) -> torch.dtype:
        """The grids' dtype (query points are cast to it)."""
        return self.volumes.dtype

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


class _MeshDistance(torch.autograd.Function):
    """Signed distances of query points whose backward is the precomputed gradient field."""

    @staticmethod
    def forward(ctx, points: torch.Tensor, distance: torch.Tensor, gradient: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(gradient)
        return distance

    @staticmethod
    def backward(ctx, grad_output: torch.Tensor) -> tuple[torch.Tensor, None, None]:
        gradient, = ctx.saved_tensors
        return grad_output[..., None] * gradient, None, None


@dataclass(frozen=True)
class MeshSDFBatch:
    """Several watertight meshes' exact signed distances, differentiable in the query points.

    Within `near` (m) of a mesh's bounding box the distance is exact (open3d closest point, sign
    by occupancy) and its gradient is the unit vector from the closest surface point (pointing
    out of the mesh); further out it is the distance to the box grown by `near`, plus `near`:
    positive and growing like the true distance, which it never exceeds. The same interface as
    `GridSDFBatch.sample`, on the CPU.
    """

    model_ids: list[str]
    scenes: list[o3d.t.geometry.RaycastingScene]
    lower: np.ndarray  # (C, 3)
    upper: np.ndarray  # (C, 3)
    near: float = 0.05
    dtype: torch.dtype = torch.float32

    @classmethod
    def from_meshes(cls, meshes: list[trimesh.Trimesh], model_ids: list[str] | None = None,
                    near: float = 0.05) -> MeshSDFBatch:
        """The batch of watertight `meshes` (named `model_ids`, default `mesh<i>`)."""
        ids = model_ids or [f"mesh{i}" for i in range(len(meshes))]
        return cls(ids, [raycasting_scene(m) for m in meshes], np.stack([m.bounds[0] for m in meshes]) - near,
                   np.stack([m.bounds[1] for m in meshes]) + near, near)

    def _query(self, index: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances (M,) and unit gradients (M, 3) of (M, 3) points of mesh `index`."""
        clamped = np.clip(points, self.lower[index], self.upper[index])
        gap = points - clamped
        distance = np.linalg.norm(gap, axis=-1) + self.near
        gradient = _unit(gap)
        near = ~gap.any(-1)
        if near.any():
            query = o3d.core.Tensor(points[near].astype(np.float32))
            scene = self.scenes[index]
            closest = scene.compute_closest_points(query)["points"].numpy().astype(np.float64)
            sign = np.where(scene.compute_occupancy(query).numpy() > 0, -1.0, 1.0)
            offset = points[near] - closest
            distance[near] = sign * np.linalg.norm(offset, axis=-1)
            gradient[near] = sign[:, None] * _unit(offset)
        return distance, gradient

    def sample(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Signed distance and gradient at `points` (C, M, 3), one row of points per mesh.

        Returns:
            (C, M) signed distances, differentiable in `points`, and (C, M, 3) gradients.
        """
        values = points.detach().cpu().double().numpy()
        distance, gradient = zip(*(self._query(i, values[i]) for i in range(len(self.model_ids))))
        distance = torch.as_tensor(np.stack(distance), dtype=points.dtype, device=points.device)
        gradient = torch.as_tensor(np.stack(gradient), dtype=points.dtype, device=points.device)
        return _MeshDistance.apply(points, distance, gradient), gradient
