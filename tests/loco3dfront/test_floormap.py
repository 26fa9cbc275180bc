import numpy as np
import pytest
import shapely
import trimesh

from loco3dfront.floormap import RoomRasterConfig, rasterize_room, signed_distance
from loco3dfront.front import read_house
from loco3dfront.procedural import build_catalog, generate_house
from loco3dfront.procedural.dataset import write_house, write_models
from tests.loco3dfront.fixtures.rooms import box_mesh, box_room, cell_centres

RES = 0.05


@pytest.fixture(scope="module")
def procedural_rooms(tmp_path_factory):
    root = tmp_path_factory.mktemp("fm")
    catalog = build_catalog(11, 1)
    write_models(catalog, root / "3D-FUTURE-model")
    rooms = []
    for index in range(2):
        path = write_house(generate_house(11, index, catalog), root / "3D-FRONT")
        rooms += read_house(path, root / "3D-FUTURE-model").rooms
    return rooms


def test_signed_distance_of_a_disc():
    size, radius = 81, 30.0
    rows, cols = np.mgrid[:size, :size]
    centre_dist = np.hypot(rows - 40, cols - 40)
    mask = centre_dist <= radius
    sd = signed_distance(mask, RES) / RES
    inside, outside = mask & (centre_dist < radius - 2), ~mask & (centre_dist > radius + 2)
    # Distance to the circle is radius - r inside and r - radius outside (in cells, to within a cell).
    assert np.abs(sd[inside] - (radius - centre_dist[inside])).max() < 1.0
    assert np.abs(sd[outside] + (centre_dist[outside] - radius)).max() < 1.0
    assert (sd[mask] > 0).all() and (sd[~mask] < 0).all()


def test_empty_room_distances_to_walls(tmp_path):
    room = box_room(tmp_path, (0.0, 0.0, 4.0, 3.0), [])
    fm = rasterize_room(room, RoomRasterConfig(resolution=RES))
    samples = fm.sample_signed_distance(np.array([[2.0, 1.5], [0.5, 1.5], [2.0, 0.2], [2.0, -0.1], [-5.0, 0.0]]))
    np.testing.assert_allclose(samples[:3], [1.5, 0.5, 0.2], atol=0.03)
    assert samples[3] < 0 and samples[4] < 0
    assert fm.walkable.sum() == pytest.approx(12.0 / RES**2, rel=0.02)


def test_lookups_agree_with_arrays(tmp_path):
    room = box_room(tmp_path, (0.0, 0.0, 3.0, 3.0), [("t", "Dining Table", box_mesh((1.0, 0.75, 0.6)), (1.5, 1.5), 0.4)])
    fm = rasterize_room(room)
    xs, zs = cell_centres(fm.shape, fm.origin, fm.resolution)
    centres = np.stack([xs.ravel(), zs.ravel()], axis=1)
    row, col = fm.world_to_cell(centres)
    np.testing.assert_array_equal(row.reshape(fm.shape), np.arange(fm.shape[0])[:, None].repeat(fm.shape[1], 1))
    np.testing.assert_array_equal(fm.is_walkable(centres).reshape(fm.shape), fm.walkable)
    np.testing.assert_array_equal(fm.is_floor(centres).reshape(fm.shape), fm.floor)
    assert fm.is_floor(np.array([[1.5, 1.5]]))[0] and not fm.is_walkable(np.array([[1.5, 1.5]]))[0]  # under the table
    assert not fm.is_floor(np.array([[-5.0, 1.0]]))[0]  # off the grid
    np.testing.assert_allclose(fm.sample_signed_distance(centres).reshape(fm.shape), fm.signed_distance, atol=1e-6)


def test_blocking_rules_and_heights(tmp_path):
    items = [
        ("table", "Dining Table", box_mesh((1.0, 0.75, 0.6)), (1.0, 1.0), 0.0),
        ("rug", "Rug", box_mesh((1.5, 0.01, 1.0)), (3.0, 1.0), 0.0),
        ("lamp", "Pendant Lamp", box_mesh((0.4, 0.3, 0.4), bottom=1.2), (3.0, 2.5), 0.0),
        ("high", "Shelf", box_mesh((0.6, 0.3, 0.3), bottom=2.0), (1.0, 2.5), 0.0),
        ("panel", "Shelf", box_mesh((1.0, 1.0, 0.01)), (2.0, 3.3), 0.0),
    ]
    room = box_room(tmp_path, (0.0, 0.0, 4.0, 4.0), items)
    fm = rasterize_room(room)
    at = lambda x, z: tuple(int(v[0]) for v in fm.world_to_cell(np.array([[x, z]])))  # noqa: E731
    assert not fm.walkable[at(1.0, 1.0)] and fm.height_max[at(1.0, 1.0)] == pytest.approx(0.75, abs=1e-5)
    assert fm.walkable[at(3.0, 1.0)] and fm.height_min[at(3.0, 1.0)] == np.inf  # rugs are no obstacle
    assert fm.walkable[at(3.0, 2.5)] and fm.height_min[at(3.0, 2.5)] == pytest.approx(1.2, abs=1e-5)
    assert fm.walkable[at(1.0, 2.5)] and fm.height_min[at(1.0, 2.5)] == pytest.approx(2.0, abs=1e-5)
    # A 1 cm panel holds no cell centre; its edges still block the row of cells it stands in.
    panel_row = at(2.0, 3.3)[0]
    blocked = ~fm.walkable[panel_row - 1 : panel_row + 2] & fm.floor[panel_row - 1 : panel_row + 2]
    assert blocked.sum() >= 1.0 / RES
    assert fm.height_max[5, 5] == -np.inf and fm.height_min[5, 5] == np.inf  # empty floor


def _band_shadow(mesh: trimesh.Trimesh, lo: float, hi: float):
    """Independent footprint: the solid cut to the height band (capped), projected to xz.

    Returns (area, outline): the union of the projected triangles, and that plus the projected
    edges (vertical panels project to lines only).
    """
    cut = mesh.slice_plane([0, lo, 0], [0, 1, 0], cap=True).slice_plane([0, hi, 0], [0, -1, 0], cap=True)
    area = shapely.union_all(shapely.polygons(cut.triangles[:, :, [0, 2]])).buffer(0)
    edges = shapely.linestrings(cut.vertices[cut.edges_unique][:, :, [0, 2]])
    return area, shapely.union_all([area, *edges])


def test_footprints_match_independent_projection(procedural_rooms):
    config = RoomRasterConfig()
    checked = 0
    for room in procedural_rooms:
        fm = rasterize_room(room, config)
        shadows = [
            _band_shadow(item.mesh(), config.block_min_height, config.block_max_height)
            for item in room.furniture
            if item.blocks_walking
        ]
        if not shadows:
            continue
        area = shapely.union_all([a for a, _ in shadows])
        outline = shapely.union_all([o for _, o in shadows])
        xs, zs = cell_centres(fm.shape, fm.origin, fm.resolution)
        covered = shapely.contains_xy(area, xs, zs) & fm.floor
        # A cell touched by the geometry has its centre within half a cell diagonal of it.
        near = shapely.contains_xy(outline.buffer(fm.resolution * 0.7072), xs, zs)
        blocked = fm.floor & ~fm.walkable
        assert not (covered & fm.walkable).any(), room.room_id  # every covered centre is blocked
        assert not (blocked & ~near).any(), room.room_id  # and only cells the geometry touches
        checked += 1
    assert checked >= 2


def test_mirrored_map_equals_rasterised_mirrored_room(procedural_rooms):
    for room in procedural_rooms[:3]:
        original = rasterize_room(room)
        flipped = original.mirrored_map()
        direct = rasterize_room(room.mirrored_room())
        assert direct.mirrored and flipped.mirrored
        np.testing.assert_allclose(direct.origin, flipped.origin, atol=1e-9)
        np.testing.assert_array_equal(direct.floor, flipped.floor)
        np.testing.assert_array_equal(direct.walkable, flipped.walkable)
        np.testing.assert_allclose(direct.signed_distance, flipped.signed_distance, atol=1e-6)
        np.testing.assert_allclose(direct.height_min, flipped.height_min, atol=1e-5)
        np.testing.assert_allclose(direct.height_max, flipped.height_max, atol=1e-5)
        np.testing.assert_array_equal(flipped.walkable, original.walkable[:, ::-1])
        point = np.array([[room.floor.representative_point().x, room.floor.representative_point().y]])
        assert flipped.is_walkable(point * [-1, 1])[0] == original.is_walkable(point)[0]
