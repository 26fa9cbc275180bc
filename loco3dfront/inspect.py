"""Drawing one built pair from a Loco-3D-FRONT dataset against its source room."""

from __future__ import annotations

from pathlib import Path

from contract.dataset import open_dataset
from contract.tables import LOCO3DFRONT
from loco3dfront.build import floor_map_from_row
from loco3dfront.floormap import RoomRasterConfig, rasterize_room
from loco3dfront.front import read_house
from loco3dfront.scene import Room


def find_room(house_json: Path, future_dir: Path, room_key: str, mirrored: bool = False) -> tuple[Room, dict]:
    """Room `room_key` (room id or instanceid) of a 3D-FRONT house JSON, mirrored if asked, and
    the reader's skips. KeyError names the rooms if there is no such room; the reader's
    HouseFormatError passes through."""
    house = read_house(house_json, future_dir)
    rooms = {room.room_id: room for room in house.rooms}
    rooms.update({room.instance_id: room for room in house.rooms})
    room = rooms.get(room_key)
    if room is None:
        raise KeyError(f"{house_json}: no room {room_key!r}; rooms: {sorted(r.room_id for r in house.rooms)}")
    return (room.mirrored_room() if mirrored else room), dict(house.skips)


def inspect_room(house_json: Path, room_key: str, out: Path, future_dir: Path,
                 raster: RoomRasterConfig = RoomRasterConfig(), mirrored: bool = False) -> dict:
    """Draw one room of a 3D-FRONT house JSON (by room id or instanceid) to a PNG; returns the
    room id and the reader's skips. KeyError names the rooms if there is no such room; the
    reader's HouseFormatError and MeshLoadError pass through."""
    from loco3dfront.render import draw_room  # noqa: PLC0415 - matplotlib only when drawing

    room, skips = find_room(house_json, future_dir, room_key, mirrored)
    draw_room(room, rasterize_room(room, raster), out)
    return {"room": room.room_id, "png": str(out), "skips": skips}


def inspect_pair(dataset: Path, sample_id: str, out: Path) -> Path:
    """Write a top-down PNG of pair `sample_id` of the Loco-3D-FRONT build in folder `dataset`:
    floor map, furniture, path, feet, start/goal; KeyError if there is no such pair."""
    from loco3dfront.render import draw_pair  # noqa: PLC0415 - matplotlib only when drawing

    built = open_dataset(dataset, LOCO3DFRONT)
    pair = built.row("pairs", sample_id=sample_id)
    room_row = built.row("rooms", room_id=pair["room_id"], mirrored=pair["mirrored"])
    front, future = built.source_folder("front"), built.source_folder("future")
    room, _ = find_room(front / room_row["house_path"], future, pair["room_id"], pair["mirrored"])
    pairs = built.schema("pairs")
    return draw_pair(
        room, floor_map_from_row(room_row), pairs.array(pair, "joints_world"), pairs.array(pair, "root"),
        pairs.array(pair, "canonical_to_world"),
        f"{sample_id}\n{pair['texts'][0] if pair['texts'] else ''}", out,
    )
