import json
from collections import Counter

import numpy as np
import pytest

from loco3dfront.floormap import RoomRasterConfig, rasterize_rooms
from loco3dfront.front import HouseFormatError, iter_rooms, read_house
from loco3dfront.procedural import ProceduralConfig, build_catalog, generate_house
from loco3dfront.procedural.dataset import write_house, write_models
from tests.loco3dfront.fixtures.rooms import MINIMAL_DIR

MINIMAL_JSON = MINIMAL_DIR / "3D-FRONT" / "minimal_house.json"
MINIMAL_FUTURE = MINIMAL_DIR / "3D-FUTURE-model"


@pytest.fixture(scope="module")
def procedural(tmp_path_factory):
    root = tmp_path_factory.mktemp("houses")
    catalog = build_catalog(5, 1)
    write_models(catalog, root / "3D-FUTURE-model")
    houses = [generate_house(5, i, catalog, ProceduralConfig(variants_per_kind=1)) for i in range(2)]
    paths = [write_house(h, root / "3D-FRONT") for h in houses]
    return root, houses, paths


def test_procedural_round_trip(procedural):
    root, houses, paths = procedural
    for spec, path in zip(houses, paths):
        house = read_house(path, root / "3D-FUTURE-model")
        assert not house.skips
        assert [r.room_id for r in house.rooms] == [f"{spec.uid}_{r.instance_id}" for r in spec.rooms]
        for room, room_spec in zip(house.rooms, spec.rooms):
            assert room.room_type == room_spec.room_type
            assert room.floor.symmetric_difference(room_spec.polygon).area < 1e-6
            assert len(room.furniture) == len(room_spec.furniture)
            for got, want in zip(room.furniture, room_spec.furniture):
                assert got.model_id == want.model.model_id and got.category == want.model.labels.category
                np.testing.assert_allclose(got.to_world, want.to_world, atol=1e-9)
                world = want.model.mesh.copy().apply_transform(want.to_world)
                np.testing.assert_allclose(got.mesh().bounds, world.bounds, atol=1e-5)


def test_minimal_real_schema_house():
    house = read_house(MINIMAL_JSON, MINIMAL_FUTURE)
    assert [r.room_id for r in house.rooms] == ["minimal_house_LivingRoom-7", "minimal_house_Library-9"]
    assert house.skips == Counter(
        invalid_furniture=1, missing_model=1, no_model_info=1, absurd_scale=1, unresolved_ref=1,
        bad_scene_mesh=1, room_without_floor=1,
    )
    assert any("m-bad" in where and "out of range" in why for where, why in house.skip_details)
    room = house.rooms[0]
    assert room.area == pytest.approx(12.0) and room.floor_height == 0.0
    assert len(room.walls) == 1 and len(room.doors) == 1
    rotated, plain = room.furniture
    assert rotated.category == "Dining Chair" and rotated.super_category == "Chair"
    # 0.5 x 0.4 footprint, x scaled by 2, then a +90 degree yaw: 0.4 wide in x, 1.0 deep in z.
    np.testing.assert_allclose(rotated.mesh().bounds, [[0.8, 0.0, 1.0], [1.2, 0.9, 2.0]], atol=1e-9)
    np.testing.assert_allclose(plain.mesh().bounds, [[2.75, 0.0, 1.8], [3.25, 0.9, 2.2]], atol=1e-9)
    assert rotated.model_mesh() is plain.model_mesh()  # cached per model_id


def test_scan_counts_bad_json_and_bad_obj(tmp_path):
    front = tmp_path / "3D-FRONT"
    front.mkdir()
    (front / "broken.json").write_text("{ not json")
    (front / "noscene.json").write_text(json.dumps({"furniture": [], "mesh": []}))
    (front / "minimal_house.json").write_text(MINIMAL_JSON.read_text())
    scan = iter_rooms(front, MINIMAL_FUTURE, room_types=None, min_area=0.0)
    failures: Counter[str] = Counter()
    details: list[tuple[str, str]] = []
    maps = list(rasterize_rooms(scan, RoomRasterConfig(), failures, details))
    assert [room.room_id for room, _ in maps] == ["minimal_house_LivingRoom-7"]
    assert scan.skips["bad_house_json"] == 2 and scan.houses_read == 1
    assert failures == Counter(bad_model_mesh=1)
    assert "jid-broken" in details[0][1] and "out of range" in details[0][1]


def test_read_house_names_file_on_bad_json(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text("[1, 2")
    with pytest.raises(HouseFormatError, match="bad.json"):
        read_house(path, MINIMAL_FUTURE)


def test_room_filters():
    front = MINIMAL_JSON.parent
    living = iter_rooms(front, MINIMAL_FUTURE, room_types=["living"], min_area=0.0)
    assert [r.room_type for r in living] == ["LivingRoom"] and living.filtered == Counter(room_type=1)
    small = iter_rooms(front, MINIMAL_FUTURE, room_types=None, min_area=10.0)
    assert [r.room_type for r in small] == ["LivingRoom"] and small.filtered == Counter(area_too_small=1)
    with pytest.raises(ValueError, match="unknown room group"):
        iter_rooms(front, MINIMAL_FUTURE, room_types=["garage"])
