import hashlib
import json

import numpy as np
import pytest
import shapely

from loco3dfront.categories import blocks_walking
from loco3dfront.procedural import ProceduralConfig, build_catalog, generate_dataset, generate_house
from loco3dfront.procedural.dataset import house_json
from loco3dfront.procedural.models import KINDS

CONFIG = ProceduralConfig(variants_per_kind=1)


@pytest.fixture(scope="module")
def catalog():
    return build_catalog(3, 1)


@pytest.fixture(scope="module")
def houses(catalog):
    return [generate_house(3, i, catalog, CONFIG) for i in range(6)]


def test_same_seed_same_bytes(tmp_path):
    digests = []
    for run in ("a", "b"):
        generate_dataset(tmp_path / run, 1, seed=9, config=CONFIG)
        files = sorted(p for p in (tmp_path / run).rglob("*") if p.is_file())
        digests.append([(p.relative_to(tmp_path / run).as_posix(), hashlib.sha256(p.read_bytes()).hexdigest()) for p in files])
    assert digests[0] == digests[1]
    generate_dataset(tmp_path / "c", 1, seed=10, config=CONFIG)
    assert {p.name for p in (tmp_path / "c" / "3D-FRONT").iterdir()} != {p.name for p in (tmp_path / "a" / "3D-FRONT").iterdir()}


def test_models_are_watertight_with_real_labels(catalog):
    for kind, models in catalog.items():
        mesh = models[0].mesh
        assert mesh.is_watertight, kind
        assert mesh.bounds[0][1] == pytest.approx(0.0, abs=1e-6), kind
        np.testing.assert_allclose((mesh.bounds[0] + mesh.bounds[1])[[0, 2]], 0.0, atol=0.02)
    assert {k.category for k in KINDS.values()} >= {"Dining Chair", "King-size Bed", "Coffee Table", "TV Stand", "Floor Lamp", "Pendant Lamp"}


def test_furniture_rests_on_floor_inside_walls_without_overlap(houses):
    rooms = [room for house in houses for room in house.rooms]
    assert len(rooms) >= 6
    for house in houses:
        for room in house.rooms:
            floor = room.polygon
            sides = np.diff(np.reshape(floor.bounds, (2, 2)), axis=0)[0]
            assert 3.0 <= sides.min() and sides.max() <= 12.0 + 1e-9
            blocking = []
            for item in room.furniture:
                world = item.model.mesh.copy().apply_transform(item.to_world)
                if item.model.labels.mount == "ceiling":
                    assert world.bounds[1][1] == pytest.approx(house.ceiling_height, abs=1e-6)
                else:
                    assert world.bounds[0][1] == pytest.approx(0.0, abs=1e-6)  # not floating
                shadow = shapely.MultiPoint(world.vertices[:, [0, 2]]).convex_hull
                assert floor.buffer(1e-4).contains(shadow), (room.instance_id, item.model.kind)
                if blocks_walking(item.model.labels.category) and item.model.labels.mount == "floor":
                    blocking.append(shadow)
            for i, a in enumerate(blocking):
                for b in blocking[i + 1 :]:
                    assert a.intersection(b).area < 1e-6


def test_rooms_vary_in_shape_type_and_clutter(houses):
    rooms = [room for house in houses for room in house.rooms]
    assert len({len(r.plan.rects) for r in rooms}) == 2  # rectangles and L-shapes
    assert len({r.room_type for r in rooms}) >= 3
    density = [len(r.furniture) / r.polygon.area for r in rooms]
    assert max(density) > 2 * min(density)
    assert any(len(h.rooms) > 1 for h in houses)


def test_house_json_uses_the_real_schema(houses):
    data = house_json(houses[0])
    json.dumps(data)
    assert set(data) >= {"uid", "furniture", "mesh", "scene"}
    room = data["scene"]["room"][0]
    assert {"type", "instanceid", "children"} <= set(room)
    child = next(c for c in room["children"] if c["ref"].endswith("/model"))
    assert len(child["rot"]) == 4 and len(child["pos"]) == 3 and len(child["scale"]) == 3
    types = {m["type"] for m in data["mesh"]}
    assert {"Floor", "WallInner", "Ceiling"} <= types
