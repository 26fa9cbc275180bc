"""One procedural house: layout, room types and furnished rooms, deterministic per (seed, index)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon, box

from loco3dfront.procedural.config import ProceduralConfig
from loco3dfront.procedural.furnish import Furnisher, PlacedFurniture
from loco3dfront.procedural.layout import RoomPlan, house_layout
from loco3dfront.procedural.models import CatalogModel, uuid_from_rng
from motion.seeding import item_rng

ROOM_TYPES: tuple[tuple[str, float], ...] = (
    ("LivingRoom", 0.22), ("DiningRoom", 0.15), ("LivingDiningRoom", 0.12), ("Bedroom", 0.15),
    ("MasterBedroom", 0.12), ("SecondBedroom", 0.1), ("Library", 0.14),
)
EXTRAS: dict[str, tuple[str, ...]] = {
    "living": ("armchair", "plant", "floor_lamp", "bookcase", "shelf", "side_table", "sideboard", "stool", "children_cabinet"),
    "dining": ("plant", "shelf", "sideboard", "stool", "floor_lamp", "children_cabinet", "dining_chair"),
    "bedroom": ("stool", "plant", "floor_lamp", "children_cabinet", "shelf", "armchair", "side_table", "nightstand"),
    "library": ("armchair", "floor_lamp", "plant", "shelf", "stool", "side_table", "bookcase"),
}
WALL_KINDS = frozenset({"bookcase", "shelf", "sideboard", "children_cabinet", "tv_stand", "wardrobe", "desk", "nightstand"})


@dataclass(frozen=True)
class RoomSpec:
    """A generated room: what the house JSON will say about it."""

    instance_id: str
    room_type: str
    plan: RoomPlan
    furniture: list[PlacedFurniture]

    @property
    def polygon(self) -> Polygon:
        """The floor polygon (x, z)."""
        return self.plan.polygon


@dataclass(frozen=True)
class HouseSpec:
    """A generated house."""

    uid: str
    rooms: list[RoomSpec]
    ceiling_height: float


def _door_zones(plan: RoomPlan, depth: float = 1.0) -> list[Polygon]:
    """Squares on both sides of each door that blocking furniture must leave free."""
    zones = []
    for opening in plan.openings:
        if opening.type == "Door":
            (ax, az), (bx, bz) = opening.a, opening.b
            zones.append(box(min(ax, bx) - depth, min(az, bz) - 0.1, max(ax, bx) + depth, max(az, bz) + 0.1))
    return zones


def _sofa_group(f: Furnisher, rng: np.random.Generator) -> None:
    sofa = f.against_wall(f.pick("sofa" if rng.random() < 0.6 else "loveseat"))
    if sofa is None:
        return
    yaw = sofa.yaw
    front = np.array([np.sin(yaw), np.cos(yaw)])
    side = np.array([front[1], -front[0]])
    table = f.pick("coffee_table")
    sofa_front = sofa.model.mesh.bounds[1][2] * sofa.scale[2]
    center = np.array([sofa.pos[0], sofa.pos[2]]) + front * (sofa_front + 0.4 - table.mesh.bounds[0][2])
    if rng.random() < 0.6:
        f.try_place(f.pick("rug"), center, yaw)
    if f.try_place(table, center, yaw) is None or rng.random() < 0.4:
        return
    chair = f.pick("armchair")
    sign = 1.0 if rng.random() < 0.5 else -1.0
    spot = center + sign * side * (table.extents[0] / 2 + 0.45 + chair.extents[2] / 2)
    facing = -sign * side
    f.try_place(chair, spot, float(np.arctan2(facing[0], facing[1])))


def _dining_set(f: Furnisher, rng: np.random.Generator) -> None:
    table = f.free_standing(f.pick("dining_table"), axis_aligned=True)
    if table is None:
        return
    center = np.array([table.pos[0], table.pos[2]])
    yaw = table.yaw
    axis_x = np.array([np.cos(yaw), -np.sin(yaw)])
    axis_z = np.array([np.sin(yaw), np.cos(yaw)])
    half_w = table.model.extents[0] * table.scale[0] / 2
    half_d = table.model.extents[2] * table.scale[2] / 2
    chair = f.pick("dining_chair")
    per_side = 2 if half_w > 0.6 else 1
    for sign in (-1.0, 1.0):
        for k in range(per_side):
            along = (k - (per_side - 1) / 2) * (2 * half_w / per_side)
            spot = center + axis_x * along + sign * axis_z * (half_d + chair.extents[2] / 2 + 0.05)
            facing = -sign * axis_z
            f.try_place(chair, spot, float(np.arctan2(facing[0], facing[1])))
    if rng.random() < 0.7:
        f.try_place(f.pick("pendant_lamp"), center, yaw)


def _bed_group(f: Furnisher, rng: np.random.Generator, kind: str) -> None:
    model = f.pick(kind)
    scale = f.random_scale()
    spot = f.wall_spot(model.extents[0] * scale[0] + 1.2)
    if spot is None:
        return
    bed = f.against_wall(model, spot)
    if bed is None:
        return
    stand = f.pick("nightstand")
    gap = model.extents[0] * bed.scale[0] / 2 + 0.05 + stand.extents[0] / 2
    for sign in (-1.0, 1.0):
        if rng.random() < 0.8:
            f.against_wall(stand, spot, offset=sign * gap)
    if rng.random() < 0.3:
        front = np.array([np.sin(bed.yaw), np.cos(bed.yaw)])
        foot = np.array([bed.pos[0], bed.pos[2]]) + front * (model.mesh.bounds[1][2] * bed.scale[2] + 0.35)
        f.try_place(f.pick("stool"), foot, bed.yaw)


def _desk_corner(f: Furnisher) -> None:
    desk = f.against_wall(f.pick("desk"))
    if desk is None:
        return
    front = np.array([np.sin(desk.yaw), np.cos(desk.yaw)])
    spot = np.array([desk.pos[0], desk.pos[2]]) + front * (desk.model.mesh.bounds[1][2] * desk.scale[2] + 0.35)
    f.try_place(f.pick("dining_chair"), spot, desk.yaw + np.pi)


def _furnish(f: Furnisher, rng: np.random.Generator, room_type: str, clutter: float) -> None:
    kind = room_type.lower()
    groups: list[str] = []
    if "living" in kind:
        _sofa_group(f, rng)
        f.against_wall(f.pick("tv_stand"))
        groups.append("living")
    if "dining" in kind:
        _dining_set(f, rng)
        f.against_wall(f.pick("sideboard"))
        groups.append("dining")
    if "bedroom" in kind:
        _bed_group(f, rng, "single_bed" if kind == "secondbedroom" else "king_bed")
        f.against_wall(f.pick("wardrobe"))
        if rng.random() < 0.4:
            _desk_corner(f)
        groups.append("bedroom")
    if kind == "library":
        for _ in range(int(rng.integers(1, 4))):
            f.against_wall(f.pick("bookcase"))
        _desk_corner(f)
        groups.append("library")
    pool = sorted({k for g in groups for k in EXTRAS[g]})
    for _ in range(int(round(clutter * f.floor.area / f.config.area_per_extra_item))):
        extra = pool[int(rng.integers(len(pool)))]
        if extra in WALL_KINDS or rng.random() < 0.5:
            f.against_wall(f.pick(extra))
        else:
            f.free_standing(f.pick(extra))
    if rng.random() < 0.8:
        c = f.floor.representative_point()
        f.try_place(f.pick("ceiling_lamp"), np.array([c.x, c.y]), 0.0)


def generate_house(seed: int, index: int, catalog: dict[str, list[CatalogModel]], config: ProceduralConfig = ProceduralConfig()) -> HouseSpec:
    """House number `index`, seeded from (seed, "house/<index>")."""
    rng = item_rng(seed, f"house/{index}")
    uid = uuid_from_rng(rng)
    names, weights = zip(*ROOM_TYPES)
    rooms = []
    for number, plan in enumerate(house_layout(rng, config)):
        room_type = str(rng.choice(names, p=np.asarray(weights) / sum(weights)))
        room_rng = item_rng(seed, f"house/{index}/room/{number}")
        furnisher = Furnisher(room_rng, plan.polygon, _door_zones(plan), catalog, config)
        clutter = float(room_rng.uniform(*config.clutter_range))
        _furnish(furnisher, room_rng, room_type, clutter)
        rooms.append(RoomSpec(f"{room_type}-{1000 + number}", room_type, plan, furnisher.placed))
    return HouseSpec(uid=uid, rooms=rooms, ceiling_height=config.ceiling_height)
