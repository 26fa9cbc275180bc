"""Procedurally built 3D-FUTURE-style furniture models.

Model space as in 3D-FUTURE: metres, y up, the footprint centred on the origin, the base at
y = 0, the front facing +z. Volumes (everything but lamp cords) are unions of boxes, cylinders
and spheres through manifold3d, hence watertight.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

from loco3dfront import categories as cat
from motion.seeding import item_rng


def box_part(size: tuple[float, float, float], center: tuple[float, float, float]) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=size)
    mesh.apply_translation(center)
    return mesh


def cylinder_part(radius: float, bottom: float, top: float, sections: int = 20) -> trimesh.Trimesh:
    """A vertical cylinder on the y axis from y=bottom to y=top."""
    mesh = trimesh.creation.cylinder(radius=radius, height=top - bottom, sections=sections)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    mesh.apply_translation([0.0, (bottom + top) / 2.0, 0.0])
    return mesh


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    mesh = trimesh.boolean.union(parts, engine="manifold")
    mesh.vertices = np.asarray(mesh.vertices, dtype=np.float64)
    return mesh


def _legs(width: float, depth: float, height: float, leg: float) -> list[trimesh.Trimesh]:
    inset_x, inset_z = width / 2 - leg / 2, depth / 2 - leg / 2
    return [
        box_part((leg, height, leg), (sx * inset_x, height / 2, sz * inset_z))
        for sx in (-1, 1)
        for sz in (-1, 1)
    ]


def table(rng: np.random.Generator, width: tuple[float, float], depth: tuple[float, float], height: tuple[float, float]) -> trimesh.Trimesh:
    """Four legs and a top."""
    w, d, h = rng.uniform(*width), rng.uniform(*depth), rng.uniform(*height)
    top = rng.uniform(0.03, 0.05)
    return _union([box_part((w, top, d), (0, h - top / 2, 0)), *_legs(w, d, h - top + 0.005, rng.uniform(0.04, 0.07))])


def chair(rng: np.random.Generator, arms: bool = False) -> trimesh.Trimesh:
    """Legs, seat, a backrest at -z and optional arms."""
    w = rng.uniform(0.42, 0.5) + (0.25 if arms else 0.0)
    d, seat = rng.uniform(0.45, 0.55), rng.uniform(0.42, 0.48)
    back = rng.uniform(0.8, 0.95) if not arms else rng.uniform(0.75, 0.9)
    parts = [box_part((w, 0.05, d), (0, seat - 0.025, 0)), *_legs(w, d, seat - 0.045, 0.04)]
    parts.append(box_part((w, back - seat + 0.05, 0.05), (0, (seat + back) / 2 - 0.025, -d / 2 + 0.025)))
    if arms:
        parts += [box_part((0.1, 0.25, d), (sx * (w / 2 - 0.05), seat + 0.1, 0)) for sx in (-1, 1)]
    return _union(parts)


def stool(rng: np.random.Generator) -> trimesh.Trimesh:
    """A round seat on a pedestal."""
    r, h = rng.uniform(0.17, 0.23), rng.uniform(0.42, 0.5)
    return _union([cylinder_part(r, h - 0.05, h), cylinder_part(0.04, 0.04, h - 0.04), cylinder_part(r * 0.8, 0.0, 0.05)])


def sofa(rng: np.random.Generator, seats: int) -> trimesh.Trimesh:
    """Base, backrest at -z and two arms."""
    w = rng.uniform(0.6, 0.7) * seats + 0.4
    d, base, back = rng.uniform(0.8, 0.95), rng.uniform(0.38, 0.45), rng.uniform(0.75, 0.9)
    arm = rng.uniform(0.15, 0.22)
    return _union([
        box_part((w, base, d), (0, base / 2, 0)),
        box_part((w, back, 0.22), (0, back / 2, -d / 2 + 0.11)),
        *[box_part((arm, base + 0.2, d), (sx * (w / 2 - arm / 2), (base + 0.2) / 2, 0)) for sx in (-1, 1)],
    ])


def bed(rng: np.random.Generator, width: tuple[float, float]) -> trimesh.Trimesh:
    """Frame with mattress and a headboard at -z."""
    w, length = rng.uniform(*width), rng.uniform(2.0, 2.15)
    frame = rng.uniform(0.45, 0.55)
    head = rng.uniform(0.9, 1.2)
    return _union([
        box_part((w, frame, length), (0, frame / 2, 0)),
        box_part((w + 0.04, head, 0.08), (0, head / 2, -length / 2 + 0.04)),
    ])


def cabinet(rng: np.random.Generator, width: tuple[float, float], depth: tuple[float, float], height: tuple[float, float]) -> trimesh.Trimesh:
    """A closed box on a recessed plinth."""
    w, d, h = rng.uniform(*width), rng.uniform(*depth), rng.uniform(*height)
    plinth = 0.08
    return _union([box_part((w - 0.04, plinth + 0.01, d - 0.04), (0, (plinth + 0.01) / 2, 0)), box_part((w, h - plinth, d), (0, plinth + (h - plinth) / 2, 0))])


def open_shelf(rng: np.random.Generator, width: tuple[float, float], height: tuple[float, float]) -> trimesh.Trimesh:
    """Sides, back, top, bottom and shelf boards: thin panels with open bays in front."""
    w, d, h = rng.uniform(*width), rng.uniform(0.3, 0.4), rng.uniform(*height)
    t = 0.02
    boards = int(h // 0.38)
    parts = [
        box_part((t, h, d), (-w / 2 + t / 2, h / 2, 0)),
        box_part((t, h, d), (w / 2 - t / 2, h / 2, 0)),
        box_part((w, h, t), (0, h / 2, -d / 2 + t / 2)),
    ]
    parts += [box_part((w, t, d), (0, y, 0)) for y in np.linspace(t / 2, h - t / 2, boards + 1)]
    return _union(parts)


def plant(rng: np.random.Generator) -> trimesh.Trimesh:
    """A pot with a ball of foliage."""
    pot_r, pot_h = rng.uniform(0.12, 0.2), rng.uniform(0.25, 0.4)
    leaves = rng.uniform(0.25, 0.4)
    ball = trimesh.creation.icosphere(subdivisions=2, radius=leaves)
    ball.apply_translation([0, pot_h + leaves * 0.9, 0])
    return _union([cylinder_part(pot_r, 0.0, pot_h), cylinder_part(0.02, pot_h - 0.05, pot_h + 0.2), ball])


def floor_lamp(rng: np.random.Generator) -> trimesh.Trimesh:
    """Base disc, pole and a shade."""
    h = rng.uniform(1.4, 1.75)
    return _union([cylinder_part(0.16, 0.0, 0.03), cylinder_part(0.015, 0.02, h - 0.2), cylinder_part(rng.uniform(0.16, 0.22), h - 0.25, h)])


def pendant_lamp(rng: np.random.Generator) -> trimesh.Trimesh:
    """A shade hanging on a cord; the model's top (y = height) mounts on the ceiling."""
    drop = rng.uniform(0.4, 0.65)
    return _union([cylinder_part(rng.uniform(0.15, 0.3), 0.0, 0.2), cylinder_part(0.01, 0.19, drop), cylinder_part(0.06, drop - 0.02, drop)])


def ceiling_lamp(rng: np.random.Generator) -> trimesh.Trimesh:
    """A flat disc; its top mounts on the ceiling."""
    return cylinder_part(rng.uniform(0.2, 0.35), 0.0, rng.uniform(0.08, 0.14), sections=24)


def rug(rng: np.random.Generator) -> trimesh.Trimesh:
    """A thin slab on the floor."""
    return box_part((rng.uniform(1.4, 2.4), 0.01, rng.uniform(1.0, 1.8)), (0, 0.005, 0))


@dataclass(frozen=True)
class Kind:
    """A furniture kind: its real 3D-FUTURE labels, builder and how it is placed."""

    category: str
    super_category: str
    build: Callable[[np.random.Generator], trimesh.Trimesh]
    mount: str = "floor"  # "floor" or "ceiling"


KINDS: dict[str, Kind] = {
    "king_bed": Kind("King-size Bed", cat.BED, lambda r: bed(r, (1.6, 1.9))),
    "single_bed": Kind("Single bed", cat.BED, lambda r: bed(r, (0.9, 1.2))),
    "sofa": Kind("Three-Seat / Multi-seat Sofa", cat.SOFA, lambda r: sofa(r, 3)),
    "loveseat": Kind("Loveseat Sofa", cat.SOFA, lambda r: sofa(r, 2)),
    "armchair": Kind("armchair", cat.CHAIR, lambda r: chair(r, arms=True)),
    "dining_chair": Kind("Dining Chair", cat.CHAIR, chair),
    "stool": Kind("Footstool / Sofastool / Bed End Stool / Stool", cat.PIER_STOOL, stool),
    "dining_table": Kind("Dining Table", cat.TABLE, lambda r: table(r, (1.2, 1.8), (0.8, 1.0), (0.72, 0.78))),
    "coffee_table": Kind("Coffee Table", cat.TABLE, lambda r: table(r, (0.8, 1.3), (0.5, 0.7), (0.38, 0.46))),
    "side_table": Kind("Corner/Side Table", cat.TABLE, lambda r: table(r, (0.4, 0.55), (0.4, 0.55), (0.5, 0.6))),
    "desk": Kind("Desk", cat.CABINET_SHELF_DESK, lambda r: table(r, (1.0, 1.5), (0.55, 0.7), (0.72, 0.76))),
    "nightstand": Kind("Nightstand", cat.CABINET_SHELF_DESK, lambda r: cabinet(r, (0.4, 0.55), (0.35, 0.45), (0.45, 0.6))),
    "wardrobe": Kind("Wardrobe", cat.CABINET_SHELF_DESK, lambda r: cabinet(r, (1.0, 2.0), (0.55, 0.62), (1.9, 2.3))),
    "sideboard": Kind("Sideboard / Side Cabinet / Console Table", cat.CABINET_SHELF_DESK, lambda r: cabinet(r, (1.2, 1.8), (0.4, 0.5), (0.75, 0.9))),
    "tv_stand": Kind("TV Stand", cat.CABINET_SHELF_DESK, lambda r: cabinet(r, (1.4, 2.0), (0.38, 0.45), (0.4, 0.55))),
    "children_cabinet": Kind("Children Cabinet", cat.CABINET_SHELF_DESK, lambda r: cabinet(r, (0.6, 1.0), (0.35, 0.45), (0.8, 1.2))),
    "bookcase": Kind("Bookcase / jewelry Armoire", cat.CABINET_SHELF_DESK, lambda r: open_shelf(r, (0.8, 1.2), (1.8, 2.1))),
    "shelf": Kind("Shelf", cat.CABINET_SHELF_DESK, lambda r: open_shelf(r, (0.6, 1.0), (0.8, 1.3))),
    "plant": Kind("Plant", cat.OTHERS, plant),
    "floor_lamp": Kind("Floor Lamp", cat.LIGHTING, floor_lamp),
    "pendant_lamp": Kind("Pendant Lamp", cat.LIGHTING, pendant_lamp, mount="ceiling"),
    "ceiling_lamp": Kind("Ceiling Lamp", cat.LIGHTING, ceiling_lamp, mount="ceiling"),
    "rug": Kind("Rug", cat.OTHERS, rug),
}


@dataclass(frozen=True, eq=False)
class CatalogModel:
    """One built model: its model_id, kind name, model-space mesh, and the kind's labels and
    placement rule."""

    model_id: str
    kind: str
    mesh: trimesh.Trimesh
    labels: Kind

    @property
    def extents(self) -> np.ndarray:
        """(x, y, z) size of the model."""
        return self.mesh.extents


def uuid_from_rng(rng: np.random.Generator) -> str:
    """A UUID-formatted id drawn from `rng` (3D-FUTURE jids look like this)."""
    hexes = rng.bytes(16).hex()
    return f"{hexes[:8]}-{hexes[8:12]}-{hexes[12:16]}-{hexes[16:20]}-{hexes[20:]}"


def build_catalog(seed: int, variants_per_kind: int) -> dict[str, list[CatalogModel]]:
    """`variants_per_kind` models per kind, each seeded from (seed, "model/<kind>/<i>")."""
    catalog: dict[str, list[CatalogModel]] = {}
    for kind, spec in KINDS.items():
        models = []
        for variant in range(variants_per_kind):
            rng = item_rng(seed, f"model/{kind}/{variant}")
            model_id = uuid_from_rng(rng)
            models.append(CatalogModel(model_id=model_id, kind=kind, mesh=spec.build(rng), labels=spec))
        catalog[kind] = models
    return catalog
