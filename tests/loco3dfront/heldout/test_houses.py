"""The held-out houses: real-format files the readers take, furniture that is messy as real
catalogues are, laid out without overlaps, a seat type the SAMP augmentation never fits."""

import hashlib

import pytest
import shapely
from shapely.geometry import MultiPoint

from loco3dfront.front import read_house
from loco3dfront.heldout import DESIGNS, HELDOUT_KINDS, heldout_catalog, write_heldout
from loco3dfront.meshes import load_obj
from loco3dfront.procedural.models import KINDS
from pipelines.generation.scene import is_seating


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("heldout")
    return out, write_heldout(out)


def _digest(folder):
    return hashlib.sha256(b"".join(p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file())).hexdigest()


def test_every_room_is_read_back_with_all_its_furniture_and_no_skips(written):
    out, summary = written
    rooms = {}
    for path in sorted((out / "3D-FRONT").glob("*.json")):
        house = read_house(path, out / "3D-FUTURE-model")
        assert not house.skips
        rooms.update({room.room_id: room for room in house.rooms})
    assert sorted(rooms) == sorted(summary["rooms"]) and len(rooms) == len(DESIGNS) >= 4
    for design in DESIGNS:
        room = rooms[f"{design.house}_{design.room_type}-1"]
        assert len(room.furniture) == len(design.items)
        assert sum(is_seating(item) for item in room.furniture) >= 3


def test_the_models_have_loose_parts_holes_and_flipped_faces(written):
    out, summary = written
    meshes = {kind: load_obj(out / "3D-FUTURE-model" / model_id / "raw_model.obj")
              for kind, model_id in summary["models"].items()}
    assert sum(not mesh.is_watertight for mesh in meshes.values()) >= 6
    assert all(len(mesh.split(only_watertight=False)) > 1 for mesh in meshes.values())
    tub = heldout_catalog(0)["tub_chair"].mesh
    assert any(part.volume < 0 for part in tub.split(only_watertight=True))  # the flipped cushion


def test_a_seat_type_that_the_procedural_catalogue_and_so_the_samp_augmentation_never_has():
    seen = {kind.category.lower() for kind in KINDS.values()}
    new_seats = [kind.category for kind in HELDOUT_KINDS.values() if kind.super_category == "Chair"
                 and kind.category.lower() not in seen]
    assert "Lounge Chair / Cafe Chair / Office Chair" in new_seats
    assert all(any(item.kind == "office_chair" for item in design.items) for design in DESIGNS)


def test_the_furniture_stands_inside_its_room_without_overlapping(written):
    out, _ = written
    for path in sorted((out / "3D-FRONT").glob("*.json")):
        room = read_house(path, out / "3D-FUTURE-model").rooms[0]
        floor = room.floor
        footprints = [MultiPoint(item.mesh().vertices[:, [0, 2]]).convex_hull for item in room.furniture]
        for item, footprint in zip(room.furniture, footprints):
            assert floor.buffer(1e-6).contains(footprint), (path.name, item.instance_id)
        for i, a in enumerate(footprints):
            for j in range(i + 1, len(footprints)):
                assert shapely.intersection(a, footprints[j]).area < 1e-4, (path.name, i, j)


def test_the_same_seed_writes_the_same_bytes(written, tmp_path):
    out, _ = written
    write_heldout(tmp_path)
    assert _digest(tmp_path) == _digest(out)
