import json

import numpy as np
import pytest
import trimesh

from sampaug.chairs import (KINDS, MODEL_INFO, SIDECAR_FILE, ChairMetadata, build_chair, merge_model_info,
                            sample_chair_spec, write_procedural_chairs)
from sampaug.sdf import exact_signed_distance


def read_sidecar(model_dir) -> ChairMetadata:
    """The metadata sidecar a procedural chair is written with."""
    payload = json.loads((model_dir / SIDECAR_FILE).read_text())
    payload["seat_rect"] = tuple(payload["seat_rect"])
    return ChairMetadata(**payload)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("future")
    return folder, write_procedural_chairs(folder, count=2 * len(KINDS), seed=3)


def test_chairs_are_watertight_with_seat_heights_in_range(generated):
    _, chairs = generated
    for chair in chairs:
        mesh = trimesh.load(chair.obj_path, force="mesh", process=False)
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0, chair.kind.name
        low, high = chair.kind.seat_height
        assert 0.35 <= low <= chair.metadata.seat_height <= high <= 0.75


def test_model_space_convention(generated):
    _, chairs = generated
    for chair in chairs:
        mesh = trimesh.load(chair.obj_path, force="mesh", process=False)
        lower, upper = mesh.bounds
        assert lower[1] == pytest.approx(0.0, abs=1e-6)
        assert (lower[[0, 2]] + upper[[0, 2]]) == pytest.approx([0.0, 0.0], abs=1e-6)
        meta = chair.metadata
        x0, x1, z0, z1 = meta.seat_rect
        # The seat top is solid just below its surface and free just above it.
        centre = np.array([[(x0 + x1) / 2, meta.seat_height - 0.01, (z0 + z1) / 2],
                           [(x0 + x1) / 2, meta.seat_height + 0.01, (z0 + z1) / 2]])
        inside, above = exact_signed_distance(mesh, centre)
        assert inside < 0 < above
        if meta.back_front_z is not None:
            # Seat front faces +Z: the back is at the rear.
            assert meta.back_front_z == pytest.approx(z0, abs=1e-6)
            assert meta.back_top > meta.seat_height


def test_categories_and_model_info(generated):
    folder, chairs = generated
    entries = {e["model_id"]: e for e in json.loads((folder / MODEL_INFO).read_text())}
    assert len(entries) == len(chairs)
    for chair in chairs:
        entry = entries[chair.model_id]
        assert entry["category"] == chair.kind.category
        assert entry["super-category"] == chair.kind.super_category
    assert entries[chairs[0].model_id]["category"] == "Dining Chair"
    assert {e["super-category"] for e in entries.values()} == {"Chair", "Sofa", "Pier/Stool"}
    assert read_sidecar(chairs[0].obj_path.parent) == chairs[0].metadata


def test_backs_and_arms_vary():
    rng = np.random.default_rng(0)
    specs = [sample_chair_spec(rng, KINDS[name]) for name in ("dining", "office", "barstool") for _ in range(10)]
    assert {s.back_height > 0 for s in specs} == {True, False}
    assert {s.arm_height > 0 for s in specs} == {True, False}


def test_merge_keeps_foreign_entries_and_rerun_is_idempotent(tmp_path):
    foreign = [{"model_id": "room-table-1", "super-category": "Table", "category": "Dining Table",
                "extra": [1, 2]}]
    (tmp_path / MODEL_INFO).write_text(json.dumps(foreign))
    first = write_procedural_chairs(tmp_path, count=3, seed=5)
    second = write_procedural_chairs(tmp_path, count=3, seed=5)
    entries = json.loads((tmp_path / MODEL_INFO).read_text())
    assert entries[0] == foreign[0]
    assert [c.model_id for c in first] == [c.model_id for c in second]
    assert len(entries) == 4
    assert first[0].obj_path.read_bytes() == second[0].obj_path.read_bytes()
    assert not list(tmp_path.glob(".*.tmp"))


def test_merge_rejects_malformed_model_info(tmp_path):
    path = tmp_path / MODEL_INFO
    path.write_text("{not json")
    with pytest.raises(ValueError, match="model_info.json"):
        merge_model_info(path, [{"model_id": "x"}])


def test_build_chair_is_deterministic():
    spec = sample_chair_spec(np.random.default_rng(1), KINDS["office"])
    a, _ = build_chair(spec)
    b, _ = build_chair(spec)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
