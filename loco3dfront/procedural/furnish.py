"""Placing furniture in a room: against walls, in groups, and free-standing clutter.

Footprints (oriented rectangles of the scaled model extents) stay inside the floor, clear of
door swing zones and of each other; rugs and ceiling-mounted lamps may overlap furniture.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely import affinity
from shapely.geometry import Polygon, box
from shapely.prepared import prep

from loco3dfront.procedural.config import ProceduralConfig
from loco3dfront.procedural.models import CatalogModel
from loco3dfront.transforms import to_world_matrix, yaw_quaternion


@dataclass(frozen=True)
class PlacedFurniture:
    """A model placed in a room: world = T(pos) R(yaw about +y) S(scale)."""

    model: CatalogModel
    pos: tuple[float, float, float]
    yaw: float
    scale: tuple[float, float, float]

    @property
    def rot(self) -> list[float]:
        """The [x, y, z, w] quaternion."""
        return yaw_quaternion(self.yaw)

    @property
    def to_world(self) -> np.ndarray:
        """(4, 4) model -> world matrix."""
        return to_world_matrix(self.pos, self.rot, self.scale)


@dataclass(frozen=True)
class WallSpot:
    """A point on a wall with its unit tangent and inward unit normal (xz)."""

    point: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    room_along: float  # free wall length from `point` in the tangent direction

    def yaw(self) -> float:
        """Yaw that turns the model front (+z) towards the room."""
        return float(np.arctan2(self.normal[0], self.normal[1]))


class Furnisher:
    """Places models into one room's floor polygon.

    Args:
        rng: the room's generator.
        floor: the floor polygon in (x, z), counter-clockwise.
        keep_clear: zones no blocking furniture may overlap (door swings).
        catalog: models by kind.
        config: generator settings.
    """

    def __init__(self, rng: np.random.Generator, floor: Polygon, keep_clear: list[Polygon], catalog: dict[str, list[CatalogModel]], config: ProceduralConfig) -> None:
        self.rng, self.floor, self.catalog, self.config = rng, floor, catalog, config
        self._inside = prep(floor.buffer(1e-6))
        self._blockers: list[Polygon] = list(keep_clear)
        self.placed: list[PlacedFurniture] = []

    def pick(self, kind: str) -> CatalogModel:
        """A random model of a kind."""
        models = self.catalog[kind]
        return models[int(self.rng.integers(len(models)))]

    def random_scale(self) -> tuple[float, float, float]:
        """A mild per-axis scale, as 3D-FRONT rooms scale their models."""
        return tuple(float(s) for s in np.round(self.rng.uniform(0.92, 1.08, 3), 3))  # type: ignore[return-value]

    def footprint(self, model: CatalogModel, center: np.ndarray, yaw: float, scale: tuple[float, float, float]) -> Polygon:
        """The oriented footprint rectangle of a placement."""
        lo, hi = model.mesh.bounds[0], model.mesh.bounds[1]
        rect = box(lo[0] * scale[0], lo[2] * scale[2], hi[0] * scale[0], hi[2] * scale[2])
        # Yaw about +y maps model +z to (sin, cos) in (x, z): a clockwise turn in the (x, z) plane.
        rect = affinity.rotate(rect, -yaw, origin=(0, 0), use_radians=True)
        return affinity.translate(rect, center[0], center[1])

    def try_place(self, model: CatalogModel, center: np.ndarray, yaw: float, scale: tuple[float, float, float] | None = None) -> PlacedFurniture | None:
        """Place the model when its footprint fits; returns the placement or None."""
        scale = scale or self.random_scale()
        shape = self.footprint(model, center, yaw, scale)
        if not self._inside.contains(shape):
            return None
        blocks = model.kind != "rug" and model.labels.mount == "floor"
        if blocks and any(shape.intersects(other) for other in self._blockers):
            return None
        height = self.config.ceiling_height - model.mesh.bounds[1][1] * scale[1] if model.labels.mount == "ceiling" else 0.0
        placed = PlacedFurniture(model, (float(center[0]), float(height), float(center[1])), float(yaw), scale)
        if blocks:
            self._blockers.append(shape)
        self.placed.append(placed)
        return placed

    def wall_spot(self, min_length: float) -> WallSpot | None:
        """A random point on a wall edge that is at least `min_length` long."""
        coords = np.asarray(self.floor.exterior.coords)
        edges = [(a, b) for a, b in zip(coords[:-1], coords[1:]) if np.hypot(*(b - a)) >= min_length]
        if not edges:
            return None
        a, b = edges[int(self.rng.integers(len(edges)))]
        length = float(np.hypot(*(b - a)))
        tangent = (b - a) / length
        along = float(self.rng.uniform(min_length / 2, length - min_length / 2))
        normal = np.array([-tangent[1], tangent[0]])  # left of a CCW edge: inside
        return WallSpot(a + tangent * along, tangent, normal, length - along)

    def against_wall(self, model: CatalogModel, spot: WallSpot | None = None, offset: float = 0.0) -> PlacedFurniture | None:
        """Back against a wall (at `offset` along it from `spot`, or at a random spot)."""
        for _ in range(self.config.placement_tries if spot is None else 1):
            scale = self.random_scale()
            width = model.extents[0] * scale[0]
            here = spot or self.wall_spot(width + 0.05)
            if here is None:
                return None
            depth_back = -model.mesh.bounds[0][2] * scale[2]
            center = here.point + here.tangent * offset + here.normal * (depth_back + self.config.wall_gap)
            placed = self.try_place(model, center, here.yaw(), scale)
            if placed is not None:
                return placed
        return None

    def random_point(self) -> np.ndarray:
        """A uniform point of the floor polygon."""
        min_x, min_z, max_x, max_z = self.floor.bounds
        while True:
            point = self.rng.uniform([min_x, min_z], [max_x, max_z])
            if self._inside.contains(Polygon([point, point + 1e-4, point + [1e-4, 0]])):
                return point

    def free_standing(self, model: CatalogModel, axis_aligned: bool = False) -> PlacedFurniture | None:
        """Anywhere in the room, at a random (or near axis-aligned) yaw."""
        for _ in range(self.config.placement_tries):
            if axis_aligned:
                yaw = float(self.rng.integers(4)) * np.pi / 2 + float(self.rng.normal(0, 0.05))
            else:
                yaw = float(self.rng.uniform(0, 2 * np.pi))
            placed = self.try_place(model, self.random_point(), yaw)
            if placed is not None:
                return placed
        return None
