"""Furniture of the held-out rooms: other shapes, proportions and mesh quality than the
procedural catalogue (`loco3dfront.procedural.models`), as a real catalogue has them.

Every model is a set of loose, overlapping parts (no boolean union), so none is watertight as a
whole; parts miss faces where a real export would (the underside of a cushion, the inside of a
tube), and some parts have their faces flipped. The seat types include a swivel office chair
("Lounge Chair / Cafe Chair / Office Chair"), which the SAMP augmentation never fits (its
catalogue has dining chairs, armchairs, stools and sofas), a tub chair, an L-shaped sectional
sofa and a backless bench. Model space as 3D-FUTURE's: metres, y up, base at y = 0, front +z.
"""

from __future__ import annotations

import numpy as np
import trimesh

from loco3dfront import categories as cat
from loco3dfront.procedural.models import CatalogModel, Kind, box_part, cylinder_part, uuid_from_rng
from motion.seeding import item_rng


def _without_faces(mesh: trimesh.Trimesh, normal: tuple[float, float, float]) -> trimesh.Trimesh:
    """`mesh` less the faces whose normal points along `normal` (an open side: a hole)."""
    keep = mesh.face_normals @ np.asarray(normal, float) < 0.99
    return trimesh.Trimesh(mesh.vertices.copy(), mesh.faces[keep].copy(), process=False)


def _flipped(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """`mesh` with every face's winding reversed (normals pointing in)."""
    return trimesh.Trimesh(mesh.vertices.copy(), mesh.faces[:, ::-1].copy(), process=False)


def _turned(mesh: trimesh.Trimesh, yaw: float, pitch: float = 0.0,
            about: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """`mesh` tilted by `pitch` about +x, then turned by `yaw` about +y, around `about`."""
    mesh = mesh.copy()
    matrix = trimesh.transformations.rotation_matrix(yaw, [0, 1, 0], about) @ \
        trimesh.transformations.rotation_matrix(pitch, [1, 0, 0], about)
    mesh.apply_transform(matrix)
    return mesh


def _loose(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """The parts in one mesh as they are: overlapping, not merged, not repaired."""
    mesh = trimesh.util.concatenate(parts)
    return trimesh.Trimesh(np.asarray(mesh.vertices, np.float64), mesh.faces, process=False)


def office_chair(rng: np.random.Generator) -> trimesh.Trimesh:
    """A swivel chair: five spokes on castors, a gas column, a round seat open underneath, a
    tilted backrest on a stem and two armrests."""
    seat_r, seat = rng.uniform(0.23, 0.27), rng.uniform(0.46, 0.52)
    spokes = [_turned(box_part((0.05, 0.04, 0.34), (0.0, 0.08, 0.17)), k * 2 * np.pi / 5) for k in range(5)]
    castors = [cylinder_part(0.03, 0.0, 0.06, sections=10).apply_translation(
        [0.32 * np.sin(k * 2 * np.pi / 5), 0.0, 0.32 * np.cos(k * 2 * np.pi / 5)]) for k in range(5)]
    column = _without_faces(cylinder_part(0.03, 0.08, seat - 0.06, sections=12), (0, 1, 0))
    cushion = _without_faces(cylinder_part(seat_r, seat - 0.07, seat, sections=28), (0, -1, 0))
    back_h = rng.uniform(0.45, 0.6)
    backrest = _turned(box_part((0.44, back_h, 0.06), (0.0, seat + 0.12 + back_h / 2, -seat_r + 0.02)), 0.0,
                       pitch=-0.15, about=(0.0, seat + 0.12, -seat_r + 0.02))
    stem = box_part((0.06, 0.2, 0.03), (0.0, seat + 0.04, -seat_r - 0.01))
    arms = [box_part((0.06, 0.03, 0.3), (sx * (seat_r + 0.02), seat + 0.22, 0.0)) for sx in (-1, 1)]
    posts = [box_part((0.03, 0.22, 0.03), (sx * (seat_r + 0.02), seat + 0.1, -0.05)) for sx in (-1, 1)]
    return _loose([*spokes, *castors, column, cushion, backrest, stem, *arms, *posts])


def tub_chair(rng: np.random.Generator) -> trimesh.Trimesh:
    """A low round armchair: a drum base, a cushion with flipped faces, and a back that wraps
    three quarters of the seat as separate staves."""
    radius, seat = rng.uniform(0.36, 0.42), rng.uniform(0.4, 0.44)
    base = _without_faces(cylinder_part(radius, 0.0, seat - 0.08, sections=32), (0, -1, 0))
    cushion = _flipped(cylinder_part(radius - 0.06, seat - 0.09, seat, sections=32))
    top = rng.uniform(0.7, 0.78)
    staves = []
    for angle in np.linspace(np.pi / 2, 3 * np.pi / 2, 9):  # from the left side round the back to the right
        x, z = np.sin(angle) * (radius - 0.05), np.cos(angle) * (radius - 0.05)
        staves.append(_turned(box_part((0.16, top - seat + 0.1, 0.09), (0.0, (seat - 0.1 + top) / 2, 0.0)), angle)
                      .apply_translation([x, 0.0, z]))
    return _loose([base, cushion, *staves])


def sectional_sofa(rng: np.random.Generator) -> trimesh.Trimesh:
    """An L-shaped sofa: a long run and a chaise on the right, each base open underneath, their
    cushions as separate loose parts, backs along -z and the left end."""
    length, depth, chaise = rng.uniform(2.4, 2.9), rng.uniform(0.9, 1.0), rng.uniform(1.5, 1.7)
    base_h, seat = 0.3, rng.uniform(0.42, 0.46)
    half = length / 2
    parts = [
        _without_faces(box_part((length, base_h, depth), (0.0, base_h / 2, 0.0)), (0, -1, 0)),
        _without_faces(box_part((depth, base_h, chaise), (half - depth / 2, base_h / 2, -depth / 2 + chaise / 2)), (0, -1, 0)),
        box_part((length, 0.8, 0.22), (0.0, 0.4, -depth / 2 + 0.11)),
        box_part((0.2, seat + 0.18, depth), (-half + 0.1, (seat + 0.18) / 2, 0.0)),
    ]
    cushions = int(round(length / 0.75))
    width = (length - 0.2 - depth) / max(cushions - 1, 1)
    for k in range(cushions - 1):
        x = -half + 0.2 + width * (k + 0.5)
        parts.append(box_part((width - 0.01, seat - base_h, depth - 0.24), (x, (base_h + seat) / 2, 0.11)))
    parts.append(box_part((depth - 0.02, seat - base_h, chaise - 0.24), (half - depth / 2, (base_h + seat) / 2, -depth / 2 + 0.22 + (chaise - 0.24) / 2)))
    return _loose(parts)


def bench(rng: np.random.Generator) -> trimesh.Trimesh:
    """A backless bench: a slatted top (separate slats) on two trestles."""
    length, depth, height = rng.uniform(1.1, 1.5), rng.uniform(0.36, 0.42), rng.uniform(0.43, 0.47)
    slats = [box_part((length, 0.035, depth / 4 - 0.01), (0.0, height - 0.0175, -depth / 2 + (k + 0.5) * depth / 4))
             for k in range(4)]
    trestles = [box_part((0.05, height - 0.035, depth - 0.04), (sx * (length / 2 - 0.12), (height - 0.035) / 2, 0.0))
                for sx in (-1, 1)]
    return _loose([*slats, *trestles])


def pedestal_table(rng: np.random.Generator) -> trimesh.Trimesh:
    """A round table on a single column and a disc foot."""
    radius, height = rng.uniform(0.5, 0.6), rng.uniform(0.73, 0.76)
    return _loose([cylinder_part(radius, height - 0.03, height, sections=40),
                   _without_faces(cylinder_part(0.06, 0.03, height - 0.03, sections=14), (0, 1, 0)),
                   cylinder_part(0.3, 0.0, 0.03, sections=24)])


def sled_coffee_table(rng: np.random.Generator) -> trimesh.Trimesh:
    """A glass top (a thin slab) on two sled frames of thin bars."""
    width, depth, height = rng.uniform(1.0, 1.3), rng.uniform(0.55, 0.7), rng.uniform(0.36, 0.42)
    parts = [box_part((width, 0.012, depth), (0.0, height - 0.006, 0.0))]
    for sx in (-1, 1):
        x = sx * (width / 2 - 0.08)
        parts += [box_part((0.02, 0.02, depth - 0.04), (x, 0.01, 0.0)),
                  box_part((0.02, height - 0.032, 0.02), (x, (height - 0.012) / 2, -depth / 2 + 0.04)),
                  box_part((0.02, height - 0.032, 0.02), (x, (height - 0.012) / 2, depth / 2 - 0.04)),
                  box_part((0.02, 0.02, depth - 0.04), (x, height - 0.022, 0.0))]
    return _loose(parts)


def desk(rng: np.random.Generator) -> trimesh.Trimesh:
    """A top on two closed side panels, with a modesty panel at the back (-z)."""
    width, depth, height = rng.uniform(1.2, 1.6), rng.uniform(0.6, 0.75), rng.uniform(0.72, 0.76)
    return _loose([box_part((width, 0.03, depth), (0.0, height - 0.015, 0.0)),
                   *[box_part((0.03, height - 0.03, depth - 0.02), (sx * (width / 2 - 0.015), (height - 0.03) / 2, 0.0))
                     for sx in (-1, 1)],
                   box_part((width - 0.06, 0.35, 0.02), (0.0, height - 0.2, -depth / 2 + 0.04))])


def media_cabinet(rng: np.random.Generator) -> trimesh.Trimesh:
    """A long low cabinet on hairpin legs, its carcass open underneath."""
    width, depth, height = rng.uniform(1.6, 2.2), rng.uniform(0.38, 0.45), rng.uniform(0.5, 0.6)
    legs = [box_part((0.02, 0.2, 0.02), (sx * (width / 2 - 0.08), 0.1, sz * (depth / 2 - 0.06)))
            for sx in (-1, 1) for sz in (-1, 1)]
    return _loose([_without_faces(box_part((width, height - 0.2, depth), (0.0, 0.2 + (height - 0.2) / 2, 0.0)), (0, -1, 0)), *legs])


def tall_cabinet(rng: np.random.Generator) -> trimesh.Trimesh:
    """A tall glazed cabinet: a carcass open at the back (-z), shelves inside as loose boards."""
    width, depth, height = rng.uniform(0.8, 1.0), rng.uniform(0.4, 0.45), rng.uniform(1.8, 2.0)
    carcass = _without_faces(box_part((width, height, depth), (0.0, height / 2, 0.0)), (0, 0, -1))
    shelves = [box_part((width - 0.04, 0.02, depth - 0.04), (0.0, y, 0.0)) for y in np.linspace(0.4, height - 0.4, 4)]
    return _loose([carcass, *shelves])


def arc_lamp(rng: np.random.Generator) -> trimesh.Trimesh:
    """A marble block with a pole that arcs forward (+z) over a seat, the shade at 1.7-1.9 m."""
    reach, top = rng.uniform(1.2, 1.5), rng.uniform(1.7, 1.9)
    parts = [box_part((0.3, 0.25, 0.3), (0.0, 0.125, 0.0))]
    angles = np.linspace(0.0, np.pi / 2, 10)
    points = np.stack([np.zeros_like(angles), 0.25 + (top + 0.15 - 0.25) * np.sin(angles), reach * (1 - np.cos(angles))], 1)
    for a, b in zip(points[:-1], points[1:]):
        segment = trimesh.creation.cylinder(radius=0.012, segment=[a, b], sections=8)
        parts.append(segment)
    parts.append(_without_faces(cylinder_part(0.2, top - 0.2, top, sections=20), (0, -1, 0)).apply_translation([0, 0, reach]))
    return _loose(parts)


def potted_tree(rng: np.random.Generator) -> trimesh.Trimesh:
    """A pot without a bottom, a trunk and a crown of many loose leaf clusters."""
    pot_r, pot_h, height = rng.uniform(0.18, 0.25), rng.uniform(0.3, 0.45), rng.uniform(1.5, 1.9)
    parts = [_without_faces(cylinder_part(pot_r, 0.0, pot_h, sections=20), (0, -1, 0)),
             cylinder_part(0.03, pot_h - 0.05, height - 0.3, sections=8)]
    for _ in range(14):
        leaf = trimesh.creation.icosphere(subdivisions=1, radius=rng.uniform(0.12, 0.2))
        leaf.apply_translation([rng.uniform(-0.3, 0.3), rng.uniform(height - 0.6, height - 0.15), rng.uniform(-0.3, 0.3)])
        parts.append(leaf)
    return _loose(parts)


HELDOUT_KINDS: dict[str, Kind] = {
    "office_chair": Kind("Lounge Chair / Cafe Chair / Office Chair", cat.CHAIR, office_chair),
    "tub_chair": Kind("Armchair", cat.CHAIR, tub_chair),
    "sectional_sofa": Kind("Three-Seat / Multi-person sofa", cat.SOFA, sectional_sofa),
    "bench": Kind("Footstool / Sofastool / Bed End Stool / Stool", cat.PIER_STOOL, bench),
    "pedestal_table": Kind("Dining Table", cat.TABLE, pedestal_table),
    "sled_coffee_table": Kind("Coffee Table", cat.TABLE, sled_coffee_table),
    "desk": Kind("Desk", cat.CABINET_SHELF_DESK, desk),
    "media_cabinet": Kind("TV Stand", cat.CABINET_SHELF_DESK, media_cabinet),
    "tall_cabinet": Kind("Bookcase / jewelry Armoire", cat.CABINET_SHELF_DESK, tall_cabinet),
    "arc_lamp": Kind("Floor Lamp", cat.LIGHTING, arc_lamp),
    "potted_tree": Kind("Plant", cat.OTHERS, potted_tree),
}


def _footprint_centred(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """`mesh` moved so that its xz bounding box is centred on the origin (3D-FUTURE's convention)."""
    low, high = mesh.bounds
    return mesh.apply_translation([-(low[0] + high[0]) / 2, 0.0, -(low[2] + high[2]) / 2])


def heldout_catalog(seed: int) -> dict[str, CatalogModel]:
    """One model per held-out kind, each seeded from (seed, "heldout-model/<kind>")."""
    catalog = {}
    for kind, spec in HELDOUT_KINDS.items():
        rng = item_rng(seed, f"heldout-model/{kind}")
        model_id = uuid_from_rng(rng)
        catalog[kind] = CatalogModel(model_id, kind, _footprint_centred(spec.build(rng)), spec)
    return catalog
