"""In-memory rooms read from 3D-FRONT houses: furniture instances, floor, walls, openings.

Coordinates are world metres, y up; the floor is the xz plane and 2-D geometry is (x, z).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import shapely
import trimesh
from shapely.geometry import MultiPolygon, Polygon

from loco3dfront.categories import blocks_walking, is_floor_covering
from loco3dfront.meshes import MeshLibrary
from loco3dfront.room_types import room_groups
from motion.geometry import MIRROR_X, transform_points


def transformed_mesh(vertices: np.ndarray, faces: np.ndarray, matrix: np.ndarray) -> trimesh.Trimesh:
    """A new mesh of `vertices` moved by `matrix`; winding flipped for reflections so normals stay outward."""
    faces = np.asarray(faces)
    if np.linalg.det(matrix[:3, :3]) < 0:
        faces = faces[:, ::-1]
    return trimesh.Trimesh(transform_points(matrix, np.asarray(vertices, dtype=np.float64)), faces, process=False)


@dataclass(eq=False)
class FurnitureInstance:
    """One placed 3D-FUTURE model.

    Args:
        model_id: the 3D-FUTURE model id (`<future_dir>/<model_id>/raw_model.obj`).
        category, super_category: labels from `model_info.json` (None when unlabelled).
        to_world: (4, 4) float64 model -> world matrix, T(pos) R(rot) S(scale).
        library: where the model-space mesh is loaded from (shared, cached per model_id).
        uid: the house's furniture entry uid; instance_id: the room child's instanceid.
        title: the furniture entry's title.
    """

    model_id: str
    category: str | None
    super_category: str | None
    to_world: np.ndarray
    library: MeshLibrary = field(repr=False)
    uid: str = ""
    instance_id: str = ""
    title: str = ""
    _world_mesh: trimesh.Trimesh | None = field(default=None, init=False, repr=False)

    @property
    def blocks_walking(self) -> bool:
        """Whether a standing person cannot pass through it (ceiling lamps and rugs do not block)."""
        return blocks_walking(self.category)

    @property
    def is_obstacle(self) -> bool:
        """Whether it occupies space at all for whole-body checks (floor coverings do not)."""
        return not is_floor_covering(self.category)

    def model_mesh(self) -> trimesh.Trimesh:
        """The model-space mesh (shared cache; do not modify). Raises MeshLoadError."""
        return self.library.model(self.model_id)

    def mesh(self) -> trimesh.Trimesh:
        """The mesh in world coordinates, built on first use and cached. Raises MeshLoadError."""
        if self._world_mesh is None:
            model = self.model_mesh()
            self._world_mesh = transformed_mesh(model.vertices, model.faces, self.to_world)
        return self._world_mesh

    def mirrored(self) -> FurnitureInstance:
        """The same instance in the room mirrored by x -> -x."""
        return replace(self, to_world=MIRROR_X @ self.to_world)


@dataclass(frozen=True, eq=False)
class SceneMesh:
    """A house mesh entry (floor, wall, door, window, ...) in world coordinates."""

    uid: str
    type: str
    vertices: np.ndarray
    faces: np.ndarray

    def mesh(self) -> trimesh.Trimesh:
        """As a trimesh (new object each call)."""
        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    def mirrored(self) -> SceneMesh:
        """The mesh mirrored by x -> -x (winding flipped)."""
        return SceneMesh(self.uid, self.type, self.vertices * [-1.0, 1.0, 1.0], self.faces[:, ::-1].copy())


def mirror_polygon(polygon: Polygon | MultiPolygon) -> Polygon | MultiPolygon:
    """The polygon with x negated."""
    return shapely.transform(polygon, lambda xy: xy * np.array([-1.0, 1.0]))


@dataclass(frozen=True, eq=False)
class Room:
    """One room of a house.

    Args:
        room_id: `<house JSON stem>_<room instanceid>` (ATISS).
        room_type: the 3D-FRONT `type`, e.g. "LivingRoom".
        house_path: the house JSON it came from.
        instance_id: the room's `instanceid`.
        floor: the floor area in the xz plane (x first, z second), from the `Floor` meshes.
        floor_height: world y of the floor (median of the floor mesh vertices).
        furniture: the valid furniture instances.
        walls, doors, windows: the room's wall (`Wall*`), `Door` and `Window`/`BayWindow` meshes.
        extras: its other meshes (ceiling, baseboards, ...).
        mirrored: whether this is the room with x negated.
    """

    room_id: str
    room_type: str
    house_path: Path
    instance_id: str
    floor: Polygon | MultiPolygon
    floor_height: float
    furniture: list[FurnitureInstance]
    walls: list[SceneMesh] = field(default_factory=list)
    doors: list[SceneMesh] = field(default_factory=list)
    windows: list[SceneMesh] = field(default_factory=list)
    extras: list[SceneMesh] = field(default_factory=list)
    mirrored: bool = False

    @property
    def area(self) -> float:
        """Floor area in square metres."""
        return float(self.floor.area)

    @property
    def groups(self) -> frozenset[str]:
        """The room-type groups (living, dining, bedroom, library) it belongs to."""
        return room_groups(self.room_type)

    def mirrored_room(self) -> Room:
        """The room with x negated (HumanML3D-style mirroring); `mirrored` toggles."""
        return replace(
            self,
            floor=mirror_polygon(self.floor),
            furniture=[f.mirrored() for f in self.furniture],
            walls=[m.mirrored() for m in self.walls],
            doors=[m.mirrored() for m in self.doors],
            windows=[m.mirrored() for m in self.windows],
            extras=[m.mirrored() for m in self.extras],
            mirrored=not self.mirrored,
        )


@dataclass
class House:
    """The rooms read from one house JSON, and what was skipped, counted by reason.

    `skip_details` lists (where, reason) per skip, `where` naming the file and the entry.
    """

    path: Path
    uid: str
    rooms: list[Room]
    skips: Counter[str] = field(default_factory=Counter)
    skip_details: list[tuple[str, str]] = field(default_factory=list)

    def skip(self, reason: str, where: str, detail: str = "") -> None:
        """Count one skipped entry."""
        self.skips[reason] += 1
        self.skip_details.append((where, f"{reason}: {detail}" if detail else reason))
