"""Reader for 3D-FRONT house JSON files plus the 3D-FUTURE model folder.

Schema (official 3D-FRONT; ATISS and BlenderProc read it the same way): top-level `uid`,
`furniture` [{uid, jid, valid?, title, category?, size?}], `mesh` [{uid, jid, type, xyz, faces,
...}] with world-space vertices, and `scene.room` [{type, instanceid, children: [{ref, instanceid,
pos, rot [x, y, z, w], scale}]}], each child's `ref` naming a furniture or mesh `uid`. A child's
world transform is T(pos) R(rot) S(scale); it is applied to mesh entries too (identity in the
real data). Room-level `pos`/`rot`/`scale` are ignored, as in ATISS.

Skipped entries are counted by reason (see `SKIP_REASONS`), never dropped silently.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from loco3dfront.jsonio import read_json
from loco3dfront.meshes import MeshLibrary
from loco3dfront.model_info import ModelInfo
from loco3dfront.room_types import DEFAULT_ROOM_GROUPS, check_groups, room_groups
from loco3dfront.scene import FurnitureInstance, House, Room, SceneMesh
from loco3dfront.transforms import to_world_matrix
from motion.geometry import transform_points

__all__ = [
    "FurnitureInstance", "House", "HouseFormatError", "ReadConfig", "Room", "RoomScan",
    "SceneMesh", "SKIP_REASONS", "iter_rooms", "read_house",
]

SKIP_REASONS: dict[str, str] = {
    "invalid_furniture": "furniture entry has valid: false",
    "no_model_info": "jid not listed in model_info.json",
    "missing_model": "no <model_id>/raw_model.obj in the 3D-FUTURE folder",
    "absurd_scale": "a scale component outside [min_scale, max_scale]",
    "bad_transform": "child pos/rot/scale missing or malformed",
    "unresolved_ref": "child ref names no furniture or mesh entry",
    "bad_scene_mesh": "mesh entry with malformed xyz/faces or a face index out of range",
    "room_without_floor": "room has no usable Floor mesh",
    "duplicate_room": "room instanceid already read from this house",
    "bad_house_json": "house JSON unreadable or not in the 3D-FRONT schema",
}

WALL_PREFIX = "Wall"
DOOR_TYPES = frozenset({"Door"})
WINDOW_TYPES = frozenset({"Window", "BayWindow"})


class HouseFormatError(ValueError):
    """A house JSON that cannot be read at all; the message names the file and the reason."""


@dataclass(frozen=True)
class ReadConfig:
    """Reader thresholds. Scale bounds are ATISS's (it drops scenes outside them)."""

    min_scale: float = 1e-5
    max_scale: float = 5.0


def _load_json(path: Path) -> dict[str, Any]:
    data = read_json(path, HouseFormatError, "house JSON")
    if not isinstance(data, dict):
        raise HouseFormatError(f"{path}: top level is {type(data).__name__}, expected an object")
    for key in ("furniture", "mesh"):
        if not isinstance(data.get(key), list):
            raise HouseFormatError(f"{path}: missing or non-list '{key}'")
    scene = data.get("scene")
    if not isinstance(scene, dict) or not isinstance(scene.get("room"), list):
        raise HouseFormatError(f"{path}: missing 'scene.room' list")
    return data


def _parse_mesh_entry(entry: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (N,3), faces (M,3)) of a mesh entry; ValueError naming the defect."""
    xyz = np.asarray(entry.get("xyz", []), dtype=np.float64)
    faces = np.asarray(entry.get("faces", []))
    if xyz.ndim != 1 or xyz.size % 3 or not np.isfinite(xyz).all():
        raise ValueError(f"xyz has {xyz.size} values or non-finite ones")
    if faces.ndim != 1 or faces.size % 3 or (faces.size and not np.issubdtype(faces.dtype, np.integer)):
        raise ValueError(f"faces is not a flat list of triangle indices ({faces.size} values)")
    vertices, faces = xyz.reshape(-1, 3), faces.reshape(-1, 3).astype(np.int64)
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise ValueError(f"face index {int(faces.max())} out of range for {len(vertices)} vertices")
    return vertices, faces


def floor_polygon(meshes: list[SceneMesh]) -> Polygon | MultiPolygon:
    """Union of the floor triangles projected to xz (empty when there are none)."""
    triangles = [m.vertices[m.faces][:, :, [0, 2]] for m in meshes if len(m.faces)]
    if not triangles:
        return Polygon()
    polygons = shapely.polygons(np.concatenate(triangles))
    polygons = polygons[shapely.area(polygons) > 1e-12]
    # A tiny outward/inward buffer welds seams left by floating-point triangle edges.
    merged = shapely.union_all(polygons).buffer(1e-6, join_style="mitre").buffer(-1e-6, join_style="mitre")
    return shapely.make_valid(merged) if not merged.is_valid else merged


def read_house(
    json_path: Path,
    future_dir: Path,
    model_info: ModelInfo | None = None,
    meshes: MeshLibrary | None = None,
    config: ReadConfig = ReadConfig(),
) -> House:
    """Read one 3D-FRONT house.

    Args:
        json_path: the house JSON (`3D-FRONT/<uid>.json`).
        future_dir: the `3D-FUTURE-model` folder; model meshes load lazily from it.
        model_info: labels; read from `<future_dir>/model_info.json` when None.
        meshes: a shared mesh cache; a new one for `future_dir` when None.
        config: reader thresholds.
    Returns:
        The house with its rooms (id `<json stem>_<instanceid>`) and per-reason skip counts.
    Raises:
        HouseFormatError: the JSON is unreadable or lacks `furniture`, `mesh`, `scene.room`.
    """
    json_path = Path(json_path)
    data = _load_json(json_path)
    model_info = model_info if model_info is not None else ModelInfo.for_future_dir(future_dir)
    meshes = meshes if meshes is not None else MeshLibrary(future_dir)
    house = House(path=json_path, uid=str(data.get("uid", json_path.stem)), rooms=[])
    name = json_path.name

    furniture = {f.get("uid"): f for f in data["furniture"] if isinstance(f, dict)}
    scene_meshes: dict[str, tuple[str, np.ndarray, np.ndarray] | None] = {}
    for index, entry in enumerate(data["mesh"]):
        uid = entry.get("uid") if isinstance(entry, dict) else None
        try:
            if uid is None:
                raise ValueError("no uid")
            vertices, faces = _parse_mesh_entry(entry)
            scene_meshes[uid] = (str(entry.get("type", "")), vertices, faces)
        except (ValueError, TypeError) as error:
            house.skip("bad_scene_mesh", f"{name}:mesh[{index}] uid={uid}", str(error))
            if uid is not None:
                scene_meshes[uid] = None  # known but unusable: references to it are not "unresolved"

    seen_rooms: set[str] = set()
    for room_index, room_data in enumerate(data["scene"]["room"]):
        room = _read_room(room_data, room_index, house, furniture, scene_meshes, model_info, meshes, config)
        if room is None:
            continue
        if room.instance_id in seen_rooms:
            house.skip("duplicate_room", f"{name}:room {room.instance_id}")
            continue
        seen_rooms.add(room.instance_id)
        house.rooms.append(room)
    return house


def _read_room(
    room_data: Any,
    room_index: int,
    house: House,
    furniture: dict[str, dict[str, Any]],
    scene_meshes: dict[str, tuple[str, np.ndarray, np.ndarray] | None],
    model_info: ModelInfo,
    meshes: MeshLibrary,
    config: ReadConfig,
) -> Room | None:
    name = house.path.name
    if not isinstance(room_data, dict) or not isinstance(room_data.get("instanceid"), str):
        house.skip("bad_house_json", f"{name}:room[{room_index}]", "room without string instanceid")
        return None
    instance_id = room_data["instanceid"]
    placed: list[FurnitureInstance] = []
    by_kind: dict[str, list[SceneMesh]] = {"floor": [], "walls": [], "doors": [], "windows": [], "extras": []}
    children = room_data.get("children", [])
    for child_index, child in enumerate(children if isinstance(children, list) else []):
        ref = child.get("ref") if isinstance(child, dict) else None
        where = f"{name}:{instance_id}/children[{child_index}] ref={ref}"
        if ref in furniture:
            instance = _read_furniture(child, furniture[ref], where, house, model_info, meshes, config)
            if instance is not None:
                placed.append(instance)
        elif ref in scene_meshes:
            mesh = _read_scene_mesh(child, ref, scene_meshes[ref], where, house)
            if mesh is not None:
                by_kind[_mesh_kind(mesh.type)].append(mesh)
        else:
            house.skip("unresolved_ref", where)
    floor = floor_polygon(by_kind["floor"])
    if floor.is_empty:
        house.skip("room_without_floor", f"{name}:{instance_id}")
        return None
    floor_y = np.concatenate([m.vertices[:, 1] for m in by_kind["floor"]])
    return Room(
        room_id=f"{house.path.stem}_{instance_id}",
        room_type=str(room_data.get("type", "")),
        house_path=house.path,
        instance_id=instance_id,
        floor=floor,
        floor_height=float(np.median(floor_y)),
        furniture=placed,
        walls=by_kind["walls"],
        doors=by_kind["doors"],
        windows=by_kind["windows"],
        extras=by_kind["extras"],
    )


def _mesh_kind(mesh_type: str) -> str:
    if mesh_type == "Floor":
        return "floor"
    if mesh_type.startswith(WALL_PREFIX):
        return "walls"
    if mesh_type in DOOR_TYPES:
        return "doors"
    if mesh_type in WINDOW_TYPES:
        return "windows"
    return "extras"


def _child_matrix(child: dict[str, Any]) -> np.ndarray:
    return to_world_matrix(child["pos"], child["rot"], child["scale"])


def _read_furniture(
    child: dict[str, Any],
    entry: dict[str, Any],
    where: str,
    house: House,
    model_info: ModelInfo,
    meshes: MeshLibrary,
    config: ReadConfig,
) -> FurnitureInstance | None:
    model_id = entry.get("jid")
    if entry.get("valid", True) is False:
        house.skip("invalid_furniture", where, f"jid={model_id}")
        return None
    labels = model_info.get(model_id) if isinstance(model_id, str) else None
    if labels is None:
        house.skip("no_model_info", where, f"jid={model_id}")
        return None
    if not meshes.has_model(model_id):
        house.skip("missing_model", where, str(meshes.path(model_id)))
        return None
    try:
        scale = np.asarray(child["scale"], dtype=np.float64)
        matrix = _child_matrix(child)
    except (KeyError, TypeError, ValueError) as error:
        house.skip("bad_transform", where, str(error))
        return None
    if (scale < config.min_scale).any() or (scale > config.max_scale).any():
        house.skip("absurd_scale", where, f"scale={scale.tolist()}")
        return None
    return FurnitureInstance(
        model_id=model_id,
        category=labels.category,
        super_category=labels.super_category,
        to_world=matrix,
        library=meshes,
        uid=str(entry.get("uid", "")),
        instance_id=str(child.get("instanceid", "")),
        title=str(entry.get("title", "") or ""),
    )


def _read_scene_mesh(
    child: dict[str, Any],
    ref: str,
    parsed: tuple[str, np.ndarray, np.ndarray] | None,
    where: str,
    house: House,
) -> SceneMesh | None:
    if parsed is None:
        return None  # already counted as bad_scene_mesh
    mesh_type, vertices, faces = parsed
    try:
        matrix = _child_matrix(child) if "pos" in child else np.eye(4)
    except (KeyError, TypeError, ValueError) as error:
        house.skip("bad_transform", where, str(error))
        return None
    return SceneMesh(uid=ref, type=mesh_type, vertices=transform_points(matrix, vertices), faces=faces)


@dataclass
class RoomScan:
    """Rooms of every house JSON in a folder, filtered, with total skip counts.

    Iterate it once; afterwards `skips`/`skip_details` hold the reader's skips of all houses
    (plus `bad_house_json` for unreadable files) and `filtered` the rooms left out by the
    type/area filters, by reason.
    """

    front_dir: Path
    future_dir: Path
    room_types: tuple[str, ...] | None = DEFAULT_ROOM_GROUPS
    min_area: float = 6.0
    max_area: float = 200.0
    config: ReadConfig = ReadConfig()
    skips: Counter[str] = field(default_factory=Counter)
    skip_details: list[tuple[str, str]] = field(default_factory=list)
    filtered: Counter[str] = field(default_factory=Counter)
    houses_read: int = 0

    def house_paths(self) -> list[Path]:
        """The house JSON files, sorted by name."""
        return sorted(Path(self.front_dir).glob("*.json"))

    def __iter__(self) -> Iterator[Room]:
        model_info = ModelInfo.for_future_dir(self.future_dir)
        meshes = MeshLibrary(self.future_dir)
        groups = frozenset(check_groups(self.room_types)) if self.room_types is not None else None
        for path in self.house_paths():
            try:
                house = read_house(path, self.future_dir, model_info, meshes, self.config)
            except HouseFormatError as error:
                self.skips["bad_house_json"] += 1
                self.skip_details.append((path.name, f"bad_house_json: {error}"))
                continue
            self.houses_read += 1
            self.skips.update(house.skips)
            self.skip_details.extend(house.skip_details)
            for room in house.rooms:
                reason = room_filter_reason(room, groups, self.min_area, self.max_area)
                if reason:
                    self.filtered[reason] += 1
                else:
                    yield room


def room_filter_reason(
    room: Room, groups: frozenset[str] | None, min_area: float, max_area: float
) -> str | None:
    """None when the room is of one of `groups` (None: any) and its area in range, else why not."""
    if groups is not None and not (room_groups(room.room_type) & groups):
        return "room_type"
    if room.area < min_area:
        return "area_too_small"
    if room.area > max_area:
        return "area_too_large"
    return None


def iter_rooms(
    front_dir: Path,
    future_dir: Path,
    room_types: tuple[str, ...] | list[str] | None = DEFAULT_ROOM_GROUPS,
    min_area: float = 6.0,
    max_area: float = 200.0,
    config: ReadConfig = ReadConfig(),
) -> RoomScan:
    """Scan `front_dir/*.json`; iterate the result for rooms of the given groups and area (m²).

    `room_types` are groups (living, dining, bedroom, library); None keeps every type.
    """
    types = tuple(check_groups(tuple(room_types))) if room_types is not None else None
    return RoomScan(Path(front_dir), Path(future_dir), types, min_area, max_area, config)
