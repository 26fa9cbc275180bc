"""House layouts: rectangular and L-shaped rooms in a row, joined by doors in shared walls."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from loco3dfront.procedural.config import ProceduralConfig

Rect = tuple[float, float, float, float]  # (min_x, min_z, max_x, max_z)


@dataclass(frozen=True)
class Opening:
    """A door or window in a wall: the segment (a, b) in xz and its height range."""

    uid: str
    type: str  # "Door" or "Window"
    a: tuple[float, float]
    b: tuple[float, float]
    bottom: float
    top: float


@dataclass
class RoomPlan:
    """A room's floor (union of axis-aligned rectangles) and the openings in its walls."""

    rects: list[Rect]
    openings: list[Opening] = field(default_factory=list)

    @property
    def polygon(self) -> Polygon:
        """The floor polygon, oriented counter-clockwise in (x, z)."""
        return shapely.geometry.polygon.orient(shapely.union_all([box(*r) for r in self.rects]), 1.0)


def _side(rng: np.random.Generator, config: ProceduralConfig) -> float:
    low, mode, high = config.side_range
    return round(float(rng.triangular(low, mode, high)), 2)


def _room_rects(rng: np.random.Generator, x0: float, config: ProceduralConfig) -> tuple[list[Rect], float]:
    """The room's rectangles starting at x = x0, and the depth of its full-width part."""
    width, depth = _side(rng, config), _side(rng, config)
    if rng.random() >= config.l_shape_probability:
        return [(x0, 0.0, x0 + width, depth)], depth
    # L-shape: the far (high z) strip keeps only one side's part of the width.
    cut_w = round(float(rng.uniform(0.3, 0.5)) * width, 2)
    cut_d = round(float(rng.uniform(0.3, 0.5)) * depth, 2)
    near = (x0, 0.0, x0 + width, depth - cut_d)
    far = (x0 + cut_w, depth - cut_d, x0 + width, depth) if rng.random() < 0.5 else (x0, depth - cut_d, x0 + width - cut_w, depth)
    return [near, far], depth - cut_d


def house_layout(rng: np.random.Generator, config: ProceduralConfig) -> list[RoomPlan]:
    """1..n rooms along +x; neighbours share a wall holding a door; some rooms get a window."""
    count = int(rng.integers(config.rooms_per_house[0], config.rooms_per_house[1] + 1))
    plans: list[RoomPlan] = []
    near_depths: list[float] = []
    x0 = 0.0
    for index in range(count):
        rects, near_depth = _room_rects(rng, x0, config)
        plan = RoomPlan(rects)
        if index > 0:
            shared = min(near_depth, near_depths[-1])
            half = config.door_width / 2
            zc = round(float(rng.uniform(0.3 + half, shared - 0.3 - half)), 2)
            door = Opening(f"door-{index}", "Door", (x0, zc - half), (x0, zc + half), 0.0, config.door_height)
            plans[-1].openings.append(door)
            plan.openings.append(door)
        width = rects[0][2] - rects[0][0]
        if rng.random() < 0.7:
            half = min(float(rng.uniform(0.5, 0.8)), width / 2 - 0.3)
            xc = round(float(rng.uniform(x0 + 0.3 + half, x0 + width - 0.3 - half)), 2)
            plan.openings.append(Opening(f"window-{index}", "Window", (xc - half, 0.0), (xc + half, 0.0), 0.9, config.door_height))
        plans.append(plan)
        near_depths.append(near_depth)
        x0 = round(x0 + width, 2)
    return plans


def wall_quads(polygon: Polygon, openings: list[Opening], height: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per exterior edge of `polygon`: (vertices, faces) of its wall, with holes at the openings."""
    coords = np.asarray(polygon.exterior.coords)
    walls = []
    for a, b in zip(coords[:-1], coords[1:]):
        direction = b - a
        length = float(np.hypot(*direction))
        holes = []
        for opening in openings:
            ta = float(np.dot(np.asarray(opening.a) - a, direction)) / length**2
            tb = float(np.dot(np.asarray(opening.b) - a, direction)) / length**2
            offset = np.asarray(opening.a) - a
            on_line = abs(direction[0] * offset[1] - direction[1] * offset[0]) < 1e-6 * length
            if on_line and -1e-9 <= min(ta, tb) and max(ta, tb) <= 1 + 1e-9:
                holes.append((min(ta, tb), max(ta, tb), opening.bottom, opening.top))
        pieces, t = [], 0.0
        for t0, t1, bottom, top in sorted(holes):
            pieces.append((t, t0, 0.0, height))
            if bottom > 0:
                pieces.append((t0, t1, 0.0, bottom))
            pieces.append((t0, t1, top, height))
            t = t1
        pieces.append((t, 1.0, 0.0, height))
        vertices, faces = [], []
        for t0, t1, y0, y1 in pieces:
            if t1 - t0 < 1e-9 or y1 - y0 < 1e-9:
                continue
            p0, p1 = a + t0 * direction, a + t1 * direction
            base = len(vertices)
            vertices += [(p0[0], y0, p0[1]), (p1[0], y0, p1[1]), (p1[0], y1, p1[1]), (p0[0], y1, p0[1])]
            faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
        walls.append((np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)))
    return walls


def rect_triangles(rects: list[Rect], y: float) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of the rectangles as two triangles each at height y, facing +y."""
    vertices, faces = [], []
    for min_x, min_z, max_x, max_z in rects:
        base = len(vertices)
        vertices += [(min_x, y, min_z), (max_x, y, min_z), (max_x, y, max_z), (min_x, y, max_z)]
        faces += [(base, base + 2, base + 1), (base, base + 3, base + 2)]
    return np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)


def opening_quad(opening: Opening) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of an opening's vertical quad."""
    (ax, az), (bx, bz) = opening.a, opening.b
    vertices = np.array(
        [(ax, opening.bottom, az), (bx, opening.bottom, bz), (bx, opening.top, bz), (ax, opening.top, az)]
    )
    return vertices, np.array([(0, 1, 2), (0, 2, 3)], dtype=np.int64)
