"""Make chair meshes watertight so that their signed distance is defined, or reject them.

Repairs are tried from the least to the most invasive: clean-up only, hole filling, a manifold
union of the (repaired) connected components, and finally re-meshing a filled voxelisation. The
method used is recorded in `mesh.metadata["watertight_repair"]`. A convex hull is deliberately not
a fallback: it would fill the space above the seat that a sitting body occupies.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

VOXELS_PER_EXTENT = 96


class ChairRejected(ValueError):
    """A chair mesh that cannot be used; the message names the file and the reason."""

    def __init__(self, path: str | Path, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = str(path)
        self.reason = reason


def _is_solid(mesh: trimesh.Trimesh) -> bool:
    return len(mesh.faces) > 0 and mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0


def _cleaned(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(mesh.vertices.copy(), mesh.faces.copy(), process=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    trimesh.repair.fix_normals(mesh)
    return mesh


def _filled(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh = mesh.copy()
    trimesh.repair.fill_holes(mesh)
    trimesh.repair.fix_normals(mesh)
    return mesh


def _component_union(mesh: trimesh.Trimesh) -> trimesh.Trimesh | None:
    parts = [_filled(part) for part in mesh.split(only_watertight=False)]
    if len(parts) < 2 or not all(_is_solid(part) for part in parts):
        return None
    return trimesh.boolean.union(parts, engine="manifold")


def _voxel_remesh(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    pitch = float(mesh.extents.max()) / VOXELS_PER_EXTENT
    voxels = mesh.voxelized(pitch).fill()
    remeshed = voxels.marching_cubes
    remeshed.apply_transform(voxels.transform)
    return remeshed


def make_watertight(mesh: trimesh.Trimesh, path: str | Path) -> trimesh.Trimesh:
    """A watertight, consistently wound, positive-volume version of `mesh`.

    Args:
        mesh: the chair as loaded (any soup of triangles).
        path: the file it came from, named in the rejection message.

    Raises:
        ChairRejected: empty or non-finite geometry, or every repair failed.
    """
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise ChairRejected(path, "mesh has no faces")
    if not np.isfinite(mesh.vertices).all():
        raise ChairRejected(path, "mesh has non-finite vertex coordinates")
    cleaned = _cleaned(mesh)
    if len(cleaned.faces) == 0 or cleaned.extents.min() <= 0:
        raise ChairRejected(path, "mesh is degenerate (no area or flat)")
    # Several shells, even closed ones, may overlap; their union is needed for a correct sign.
    single_shell = cleaned.body_count == 1
    repairs = (
        ("none", lambda: cleaned if single_shell else None),
        ("fill_holes", lambda: _filled(cleaned) if single_shell else None),
        ("component_union", lambda: _component_union(cleaned)),
        ("voxel_remesh", lambda: _voxel_remesh(cleaned)),
    )
    for name, repair in repairs:
        repaired = repair()
        if repaired is not None and _is_solid(repaired):
            repaired.metadata["watertight_repair"] = name
            return repaired
    raise ChairRejected(path, "not watertight after hole filling, component union and voxel re-meshing")
