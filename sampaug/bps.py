"""Basis point sets (Prokudin et al. 2019) as TeSMo uses them (paper §3.4).

A fixed, seeded set of points uniform inside a ball of radius 1 m around the object's centre;
the object feature is each basis point's distance to the object's surface, the human feature
each basis point's distance to the nearest body joint.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
import torch
import trimesh
from scipy.spatial import cKDTree

from motion.seeding import item_rng
from sampaug.sdf import raycasting_scene


def make_basis(n: int = 1024, radius: float = 1.0, seed: int = 0) -> np.ndarray:
    """`n` points uniform in the ball of `radius` (not on its surface), shape (n, 3) float32."""
    rng = item_rng(seed, "bps-basis")
    directions = rng.standard_normal((n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    # Radius ~ U^(1/3) makes the density uniform in volume.
    radii = radius * rng.random(n) ** (1.0 / 3.0)
    return (directions * radii[:, None]).astype(np.float32)


def object_center(geometry: trimesh.Trimesh | np.ndarray) -> np.ndarray:
    """The centre of the object's axis-aligned bounding box, shape (3,)."""
    points = geometry.vertices if isinstance(geometry, trimesh.Trimesh) else np.asarray(geometry)
    return (points.min(axis=0) + points.max(axis=0)) / 2


def bps_distances(
    basis: np.ndarray, geometry: trimesh.Trimesh | np.ndarray, center: np.ndarray | None = None
) -> np.ndarray:
    """Unsigned distance from each basis point, placed around `center`, to the object.

    Args:
        basis: (n, 3) basis points relative to the centre.
        geometry: a mesh (distance to its surface) or an (m, 3) point cloud (to the nearest point).
        center: where the basis is centred; default the object's bounding-box centre.

    Returns:
        (n,) float32 distances.
    """
    center = object_center(geometry) if center is None else np.asarray(center, dtype=np.float64)
    queries = np.asarray(basis, dtype=np.float64) + center
    if isinstance(geometry, trimesh.Trimesh):
        tensor = o3d.core.Tensor(queries.astype(np.float32))
        return raycasting_scene(geometry).compute_distance(tensor).numpy().astype(np.float32)
    distances, _ = cKDTree(np.asarray(geometry, dtype=np.float64)).query(queries)
    return distances.astype(np.float32)


def bps_human(basis: torch.Tensor, joints: torch.Tensor, center: torch.Tensor | None = None) -> torch.Tensor:
    """Distance from each basis point to its nearest joint, per frame (differentiable).

    Args:
        basis: (n, 3) basis points relative to the object's centre.
        joints: (N, J, 3) joint positions per frame.
        center: (3,) the object's centre in the joints' frame; default the origin.

    Returns:
        (N, n) distances.
    """
    points = basis if center is None else basis + center
    points = points.to(joints.dtype).expand(joints.shape[0], -1, -1)
    return torch.cdist(points, joints).amin(dim=-1)
