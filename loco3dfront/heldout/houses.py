"""The held-out houses: rooms laid out by hand, unlike the procedural layouts (an L-shaped
open plan, a long narrow hall, seats turned at odd angles, a lamp arching over the floor),
furnished with the held-out catalogue (`loco3dfront.heldout.models`) and written in the real
3D-FRONT / 3D-FUTURE layout by the procedural writers, so that `generate` reads them through the
readers every house goes through. No training build reads them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from loco3dfront.heldout.models import heldout_catalog
from loco3dfront.procedural.dataset import FRONT_DIR, FUTURE_DIR, write_house, write_models
from loco3dfront.procedural.furnish import PlacedFurniture
from loco3dfront.procedural.houses import HouseSpec, RoomSpec
from loco3dfront.procedural.layout import Opening, Rect, RoomPlan
from loco3dfront.procedural.models import CatalogModel

CEILING_HEIGHT = 2.7
SUMMARY_NAME = "heldout_summary.json"


@dataclass(frozen=True)
class Placement:
    """One item of a room design: a held-out kind at world (x, z), turned by `yaw_deg` (0: its
    front faces +z)."""

    kind: str
    x: float
    z: float
    yaw_deg: float


@dataclass(frozen=True)
class RoomDesign:
    """A hand-made room: its house name, room type, floor rectangles, openings and furniture."""

    house: str
    room_type: str
    rects: tuple[Rect, ...]
    openings: tuple[Opening, ...]
    items: tuple[Placement, ...]


def _door(uid: str, a: tuple[float, float], b: tuple[float, float]) -> Opening:
    return Opening(uid, "Door", a, b, 0.0, 2.05)


def _window(uid: str, a: tuple[float, float], b: tuple[float, float]) -> Opening:
    return Opening(uid, "Window", a, b, 0.9, 2.1)


DESIGNS: tuple[RoomDesign, ...] = (
    RoomDesign("heldout-lounge", "LivingRoom", ((0.0, 0.0, 6.4, 4.4),),
               (_window("w0", (1.6, 0.0), (3.6, 0.0)), _door("d0", (6.4, 1.0), (6.4, 1.9))),
               (Placement("sectional_sofa", 2.6, 3.55, 180.0), Placement("sled_coffee_table", 2.4, 2.1, 0.0),
                Placement("tub_chair", 4.9, 1.6, -63.0), Placement("office_chair", 0.95, 1.25, 34.0),
                Placement("media_cabinet", 2.6, 0.24, 0.0), Placement("arc_lamp", 4.75, 3.45, 180.0),
                Placement("potted_tree", 0.5, 3.9, 0.0))),
    RoomDesign("heldout-study", "Library", ((0.0, 0.0, 4.2, 3.8),),
               (_window("w0", (2.4, 0.0), (3.6, 0.0)), _door("d0", (0.0, 2.6), (0.0, 3.5))),
               (Placement("desk", 1.3, 0.4, 0.0), Placement("office_chair", 1.45, 1.35, 28.0),
                Placement("tall_cabinet", 3.97, 1.0, -90.0), Placement("tall_cabinet", 3.97, 1.85, -90.0),
                Placement("bench", 1.8, 3.58, 180.0), Placement("tub_chair", 3.05, 2.95, -140.0),
                Placement("potted_tree", 0.55, 2.0, 0.0))),
    RoomDesign("heldout-dining", "LivingDiningRoom", ((0.0, 0.0, 6.0, 3.6), (0.0, 3.6, 3.4, 6.0)),
               (_door("d0", (6.0, 0.8), (6.0, 1.7)), _window("w0", (0.0, 4.2), (0.0, 5.4))),
               (Placement("pedestal_table", 1.7, 4.6, 0.0), Placement("office_chair", 0.72, 4.6, 90.0),
                Placement("office_chair", 2.9, 5.15, -125.0), Placement("bench", 2.0, 0.22, 0.0),
                Placement("tub_chair", 4.6, 2.6, -130.0), Placement("sled_coffee_table", 4.0, 1.35, 17.0),
                Placement("media_cabinet", 5.78, 2.4, -90.0), Placement("tall_cabinet", 0.23, 1.8, 90.0),
                Placement("potted_tree", 0.55, 3.2, 0.0))),
    RoomDesign("heldout-hall", "LivingRoom", ((0.0, 0.0, 8.0, 3.0),),
               (_door("d0", (0.0, 1.1), (0.0, 2.0)), _window("w0", (5.0, 0.0), (6.2, 0.0))),
               (Placement("bench", 1.6, 0.22, 0.0), Placement("office_chair", 4.0, 2.2, 203.0),
                Placement("tall_cabinet", 2.2, 2.78, 180.0), Placement("tall_cabinet", 6.3, 2.78, 180.0),
                Placement("tub_chair", 6.6, 0.85, -50.0), Placement("desk", 7.62, 1.7, -90.0),
                Placement("potted_tree", 4.8, 0.45, 0.0), Placement("arc_lamp", 3.1, 0.95, 0.0))),
)


def _room(design: RoomDesign, catalog: dict[str, CatalogModel]) -> RoomSpec:
    furniture = [PlacedFurniture(catalog[item.kind], (item.x, 0.0, item.z), float(np.radians(item.yaw_deg)), (1.0, 1.0, 1.0))
                 for item in design.items]
    return RoomSpec(f"{design.room_type}-1", design.room_type, RoomPlan(list(design.rects), list(design.openings)), furniture)


def heldout_houses(seed: int = 0) -> tuple[dict[str, CatalogModel], list[HouseSpec]]:
    """The held-out catalogue (seeded from `seed`) and one house per room design."""
    catalog = heldout_catalog(seed)
    return catalog, [HouseSpec(design.house, [_room(design, catalog)], CEILING_HEIGHT) for design in DESIGNS]


def write_heldout(out: Path, seed: int = 0) -> dict:
    """Write the held-out houses under `out` (`3D-FRONT/`, `3D-FUTURE-model/`, and
    `heldout_summary.json` naming their rooms); returns the summary."""
    out = Path(out)
    catalog, houses = heldout_houses(seed)
    write_models({kind: [model] for kind, model in catalog.items()}, out / FUTURE_DIR)
    for house in houses:
        write_house(house, out / FRONT_DIR)
    summary = {"seed": seed, "houses": len(houses),
               "rooms": [f"{house.uid}_{room.instance_id}" for house in houses for room in house.rooms],
               "models": {kind: model.model_id for kind, model in catalog.items()}}
    (out / SUMMARY_NAME).write_text(json.dumps(summary, indent=1), encoding="utf-8")
    return summary
