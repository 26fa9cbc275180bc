"""Collecting what the viewer shows: rooms, chairs and motions in the world frame."""

import dataclasses
import json

import numpy as np
import pytest

from contract.dataset import open_dataset
from contract.parquet import write_table_file
from contract.tables import BODY_SAMPLES, NAV_SAMPLES
from loco3dfront.front import read_house
from motion.geometry import transform_points
from pipelines.viewer.scene import (
    HIGHLIGHT,
    ViewerInputError,
    source_folder,
    dataset_panel,
    floor_mesh,
    generate_panel,
    room_surroundings,
    samples_panel,
    samples_row,
)
from sampaug.objects import placed_chair


def _pairs(data):
    built = open_dataset(data / "loco3dfront")
    return built, built.table("pairs").to_pylist()


def _room(data, room_id):
    house = next((data / "sources" / "3D-FRONT").glob("*.json"))
    return next(r for r in read_house(house, data / "sources" / "3D-FUTURE-model").rooms if r.room_id == room_id)


def _colour(mesh):
    return tuple(int(c) for c in mesh.visual.material.baseColorFactor[:3])


def test_floor_mesh_covers_the_floor_polygon_at_floor_height_facing_up(view_data):
    _, pairs = _pairs(view_data)
    room = _room(view_data, pairs[0]["room_id"])
    floor = floor_mesh(room)
    assert floor.area == pytest.approx(room.area, rel=1e-6)
    assert np.allclose(floor.vertices[:, 1], room.floor_height)
    assert (floor.face_normals[:, 1] > 0.99).all()


def test_room_surroundings_hold_floor_and_furniture_and_highlight_the_target(view_data):
    _, pairs = _pairs(view_data)
    room = _room(view_data, pairs[0]["room_id"])
    shown = [f for f in room.furniture if f.blocks_walking or not f.is_obstacle]
    target = shown[0].instance_id
    surroundings = room_surroundings(room, highlight=target)
    geometry = surroundings.meshes.geometry
    assert set(geometry) == {"floor", *(f.instance_id for f in shown)}
    assert _colour(geometry[target]) == HIGHLIGHT
    assert all(_colour(geometry[f.instance_id]) != HIGHLIGHT for f in shown[1:])
    assert np.allclose(geometry[target].vertices, shown[0].mesh().vertices)
    assert surroundings.floor_y == room.floor_height
    both = room_surroundings(room, highlight=[f.instance_id for f in shown[:2]]).meshes.geometry  # a plan's seats
    assert [_colour(both[f.instance_id]) == HIGHLIGHT for f in shown[:3]] == [True, True, False][:len(shown[:3])]


def test_a_pair_is_shown_in_its_room_and_a_mirrored_pair_in_the_mirrored_room(view_data):
    built, pairs = _pairs(view_data)
    by_mirror = {p["mirrored"]: p for p in pairs}
    panels = {m: dataset_panel(view_data, p["sample_id"]) for m, p in by_mirror.items()}
    for mirrored, panel in panels.items():
        assert np.array_equal(panel.joints, built.schema("pairs").array(by_mirror[mirrored], "joints_world"))
        assert panel.text == by_mirror[mirrored]["texts"][0] and panel.fps == 20
    assert panels[True].surroundings.key == panels[False].surroundings.key + "#M"
    floors = {m: p.surroundings.meshes.geometry["floor"].bounds for m, p in panels.items()}
    assert np.allclose(floors[True][:, 0], -floors[False][::-1, 0])


def test_a_samp_sample_is_shown_with_its_chair(view_data):
    built = open_dataset(view_data / "sampaug")
    row = built.table("interactions").to_pylist()[0]
    panel = dataset_panel(view_data, row["sample_id"])
    chair = placed_chair(built.manifest.extra["future"], row["model_id"], row["object_to_world"])
    (mesh,) = panel.surroundings.meshes.geometry.values()
    assert np.allclose(mesh.bounds, chair.bounds)
    assert panel.surroundings.floor_y == 0.0
    assert panel.joints.shape == (row["num_frames"], 22, 3)


def test_an_unknown_sample_or_a_root_without_datasets_is_refused(view_data, tmp_path):
    with pytest.raises(ViewerInputError, match="no-such-id"):
        dataset_panel(view_data, "no-such-id")
    with pytest.raises(ViewerInputError, match="holds neither"):
        dataset_panel(tmp_path, "x")


def _samples(tmp_path, view_data, shift=0.25):
    built, pairs = _pairs(view_data)
    pair = pairs[0]
    joints = built.schema("pairs").array(pair, "joints_world") + np.float32(shift)
    common = {"sample_id": pair["sample_id"], "text": "walk", "num_frames": pair["num_frames"]}
    body = tmp_path / "lift" / "samples.parquet"
    write_table_file(body, [{**common, "features": pair["features"], "root": pair["root"], "joints": joints,
                             "joints_world": joints, "joints_network": joints}], BODY_SAMPLES)
    nav = tmp_path / "nav" / "samples.parquet"
    write_table_file(nav, [{**common, "root": pair["root"], "root_predicted": pair["root"]}], NAV_SAMPLES)
    return pair, joints, body, nav


def test_samples_rows_are_shown_in_the_room_of_the_pair_they_answer(view_data, tmp_path):
    pair, joints, body, nav = _samples(tmp_path, view_data)
    schema, row = samples_row(body, None, pair["sample_id"])
    panel = samples_panel(body, schema, row, view_data)
    assert np.allclose(panel.joints, joints) and panel.title == "lift (body_samples)"
    assert panel.surroundings.key == pair["room_id"]
    schema, row = samples_row(nav, 0, None)
    pelvis = samples_panel(nav, schema, row, view_data).joints
    built = open_dataset(view_data / "loco3dfront")
    expected = transform_points(built.schema("pairs").array(pair, "canonical_to_world"),
                                built.schema("pairs").array(pair, "root")[:, :3])
    assert np.allclose(pelvis, expected[:, None, :], atol=1e-5)
    assert samples_panel(body, *samples_row(body, 0, None), None).surroundings is None
    with pytest.raises(ViewerInputError, match="--data"):
        samples_panel(nav, *samples_row(nav, 0, None), None)
    with pytest.raises(ViewerInputError, match="has 1 rows"):
        samples_row(body, 3, None)
    with pytest.raises(ViewerInputError, match="expected a samples table"):
        samples_row(next((view_data / "loco3dfront" / "pairs").glob("*.parquet")), 0, None)


def _generate_folder(tmp_path, view_data, inputs):
    _, pairs = _pairs(view_data)
    folder = tmp_path / "gen"
    folder.mkdir()
    np.save(folder / "motion.npy", np.zeros((30, 22, 3), np.float32))
    (folder / "report.json").write_text(json.dumps({"inputs": inputs}))
    return folder, pairs[0]


def test_a_generate_folder_is_shown_in_the_room_its_report_names(view_data, tmp_path):
    sources = view_data / "sources"
    house = next((sources / "3D-FRONT").glob("*.json"))
    room_id = _pairs(view_data)[1][0]["room_id"]
    target = next(f.instance_id for f in _room(view_data, room_id).furniture if f.blocks_walking)
    folder, _ = _generate_folder(tmp_path, view_data, {
        "front": str(house), "future": str(sources / "3D-FUTURE-model"), "room": room_id, "target": "auto", "chair": target,
        "nav_text": "walk to the chair", "interact_text": "sit down"})
    panel = generate_panel(folder)
    assert panel.text == "walk to the chair / sit down" and panel.joints.shape == (30, 22, 3)
    assert _colour(panel.surroundings.meshes.geometry[target]) == HIGHLIGHT


def test_a_generate_folder_without_room_inputs_is_shown_alone_and_broken_ones_are_refused(view_data, tmp_path):
    folder, _ = _generate_folder(tmp_path, view_data, {"nav_text": "walk"})
    assert generate_panel(folder).surroundings is None
    (folder / "report.json").write_text(json.dumps({"inputs": {"front": "/nowhere/h.json", "future": "/nowhere",
                                                               "room": "r"}}))
    with pytest.raises(ViewerInputError, match="inputs.front /nowhere/h.json is not there"):
        generate_panel(folder)
    np.save(folder / "motion.npy", np.zeros((30, 21, 3), np.float32))
    with pytest.raises(ViewerInputError, match=r"expected \(N, 22, 3\)"):
        generate_panel(folder)
    (folder / "motion.npy").unlink()
    with pytest.raises(ViewerInputError, match="no motion.npy"):
        generate_panel(folder)


def testsource_folders_of_a_build_made_elsewhere_are_found_under_the_data_root(view_data, tmp_path):
    built = open_dataset(view_data / "loco3dfront")
    moved = dataclasses.replace(built, manifest=dataclasses.replace(
        built.manifest, extra={**built.manifest.extra, "front": "elsewhere/sources/3D-FRONT", "future": "/gone"}))
    assert source_folder(moved, "front", view_data) == view_data / "sources" / "3D-FRONT"
    with pytest.raises(ViewerInputError, match="future folder /gone is not there"):
        source_folder(moved, "future", tmp_path)
