"""The Loco-3D-FRONT build end to end on tiny procedural sources."""

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import shapely
import trimesh
from scipy import ndimage
from shapely.geometry import MultiPoint

from contract.dataset import open_dataset
from loco3dfront.build import LocoBuildConfig
from loco3dfront.categories import blocks_walking
from loco3dfront.front import read_house
from loco3dfront.pairs import PairConfig
from motion.features import features_to_joints
from motion.geometry import transform_points
from motion.mirror import mirror_caption, mirror_joints
from motion.skeleton import FOOT_JOINTS, NUM_JOINTS
from pipelines.build.executor import ExecutorConfig
from pipelines.build.loco3dfront import build_loco3dfront
from tests.helpers import sources
from tests.helpers.fingerprints import check_fingerprint
from tests.helpers.other_kernels import compare_with_other_kernels

QUIET = ExecutorConfig(progress=False)
FOOT_MARGIN = 0.05
BODY = [j for j in range(NUM_JOINTS) if j not in FOOT_JOINTS]


def write_sources(root: Path) -> dict[str, Path]:
    """The module's procedural sources under `root` (with a NaN clip, a corrupt house and a missing model)."""
    front, future = sources.write_houses(root, houses=4, seed=1)
    humanml3d = sources.write_locomotion(root, clips=6, seed=2)
    nan_id = sources.add_nan_clip(humanml3d)
    bad_json = sources.corrupt_house(front)
    missing = sources.remove_one_model(future)
    return {"front": front, "future": future, "humanml3d": humanml3d, "root": root,
            "nan_id": nan_id, "bad_json": bad_json, "missing_jid": missing}


@pytest.fixture(scope="module")
def src(tmp_path_factory) -> dict[str, Path]:
    return write_sources(tmp_path_factory.mktemp("sources"))


def _config(src, out: Path) -> LocoBuildConfig:
    return LocoBuildConfig(
        humanml3d=str(src["humanml3d"]), front=str(src["front"]), future=str(src["future"]),
        out=str(out), seed=3, motions_per_shard=2, houses_per_shard=2,
        pairs=PairConfig(rooms_per_clip=3),
    )


def build_dataset(src: dict, out: Path) -> None:
    """The module's build of `write_sources`' sources (`tests.helpers.other_kernels` runs both)."""
    build_loco3dfront(_config(src, out), QUIET)


@pytest.fixture(scope="module")
def built(src, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("loco") / "loco3dfront"
    build_dataset(src, out)
    return out


def _hashes(out: Path) -> dict[str, str]:
    manifest = open_dataset(out).manifest
    return {f.path: f.sha256 for files in manifest.tables.values() for f in files}


def _footprint(mesh: trimesh.Trimesh, floor_y: float, low: float = 0.02, high: float = 1.9):
    """Exact xz footprint of the mesh triangles that reach into the blocking height band."""
    tris = mesh.triangles
    heights = tris[:, :, 1] - floor_y
    band = (heights.max(axis=1) >= low) & (heights.min(axis=1) <= high)
    polygons = [shapely.Polygon(t[:, [0, 2]]).buffer(0) for t in tris[band]]
    return shapely.union_all([p for p in polygons if not p.is_empty])


def test_every_pair_is_collision_free_against_the_source_geometry(built, src):
    pairs = open_dataset(built).table("pairs").to_pylist()
    assert len(pairs) > 0
    houses = {}
    for row in [r for r in pairs if not r["mirrored"]]:
        room_row = open_dataset(built).row("rooms", room_id=row["room_id"])
        path = src["front"] / room_row["house_path"]
        house = houses.setdefault(path, read_house(path, src["future"]))
        room = next(r for r in house.rooms if r.room_id == row["room_id"])
        n = row["num_frames"]
        joints = np.asarray(row["joints_world"]).reshape(n, 22, 3)
        # Stored joints are the stored features recovered and placed.
        c2w = np.asarray(row["canonical_to_world"]).reshape(4, 4)
        recovered = features_to_joints(np.asarray(row["features"]).reshape(n, 263))
        np.testing.assert_allclose(joints, transform_points(c2w, recovered), atol=1e-4)
        feet = MultiPoint(joints[:, FOOT_JOINTS][..., [0, 2]].reshape(-1, 2))
        assert room.floor.contains(feet)
        assert room.floor.boundary.distance(feet) >= FOOT_MARGIN - 1e-6
        body = joints[:, BODY].reshape(-1, 3)
        for item in room.furniture:
            mesh = item.mesh()
            if blocks_walking(item.category):
                footprint = _footprint(mesh, room.floor_height)
                if not footprint.is_empty:
                    assert footprint.distance(feet) >= FOOT_MARGIN - 1e-6, item.category
            if mesh.is_watertight:
                assert not mesh.contains(body).any(), f"{row['sample_id']}: body inside {item.category}"


def test_mirror_of_a_mirrored_row_equals_its_original(built):
    rows = {r["sample_id"]: r for r in open_dataset(built).table("pairs").to_pylist()}
    mirrored = [r for r in rows.values() if r["mirrored"]]
    assert mirrored and len(mirrored) * 2 == len(rows)
    for m in mirrored:
        original = rows[m["sample_id"][1:-2]]
        n = m["num_frames"]
        assert n == original["num_frames"] and m["room_id"] == original["room_id"]
        back = mirror_joints(np.asarray(m["joints_world"]).reshape(n, 22, 3))
        np.testing.assert_allclose(back, np.asarray(original["joints_world"]).reshape(n, 22, 3), atol=1e-4)
        assert [mirror_caption(t) for t in m["texts"]] == original["texts"]
        assert m["split"] == original["split"]


def test_splits_are_disjoint_by_motion_and_by_room(built):
    pairs = open_dataset(built).table("pairs", columns=["source_motion_id", "room_id", "split"]).to_pylist()
    rooms = open_dataset(built).table("rooms", columns=["room_id", "split"]).to_pylist()
    room_split = {r["room_id"]: r["split"] for r in rooms}
    motion_split = {}
    for p in pairs:
        assert room_split[p["room_id"]] == p["split"]
        assert motion_split.setdefault(p["source_motion_id"], p["split"]) == p["split"]


def test_bad_inputs_are_counted_and_the_rest_completes(built, src):
    manifest = open_dataset(built).manifest
    reasons = {r for split in manifest.rejects.values() for r in split}
    assert "bad_house_json" in reasons and "non_finite" in reasons
    room_rejects = open_dataset(built).table("room_rejects").to_pylist()
    assert any(r["item"] == src["bad_json"].name for r in room_rejects)
    rejects = open_dataset(built).table("rejects").to_pylist()
    assert any(r["item"] == src["nan_id"] and src["nan_id"] in r["details"] for r in rejects)
    counts = {k: v for split in manifest.counts.values() for k, v in split.items()}
    assert counts.get("skipped:missing_model", 0) >= 1
    assert manifest.num_rows("pairs") > 0
    assert set(manifest.stats) == {"root", "features"}


def test_one_and_two_workers_and_resume_give_identical_shards(built, src, tmp_path):
    other = tmp_path / "two"
    build_loco3dfront(_config(src, other), dataclasses.replace(QUIET, workers=2))
    assert _hashes(other) == _hashes(built)
    # A build killed part-way: half the pairs shards and their markers gone, a stale temporary.
    for marker in sorted((other / "_complete" / "pairs").glob("*.json"))[::2]:
        (other / "pairs" / marker.name.replace(".json", ".parquet")).unlink()
        marker.unlink()
    (other / "pairs" / ".train-00000-of-00009.parquet.tmp-1").write_bytes(b"partial")
    (other / "manifest.json").unlink()
    build_loco3dfront(_config(src, other), QUIET)
    assert _hashes(other) == _hashes(built)
    content = lambda out: {k: v for k, v in json.loads((out / "manifest.json").read_text()).items()
                           if k not in ("config", "config_hash", "plan_hash", "extra")}  # paths differ
    assert content(other) == content(built)
    assert not list(other.rglob("*.tmp-*"))


@pytest.mark.ray
def test_ray_backend_writes_the_same_shards(built, src, tmp_path):
    out = tmp_path / "ray"
    build_loco3dfront(_config(src, out), ExecutorConfig(backend="ray", workers=2, progress=False))
    assert _hashes(out) == _hashes(built)


def test_the_build_is_the_committed_fingerprint(built):
    """On any machine: counts exact, floats and rasters within contract.compare's tolerances."""
    assert check_fingerprint(built, "loco3dfront") == []


def test_other_cpu_kernels_write_the_same_sources_and_build_within_the_tolerances(built, tmp_path):
    comparison = compare_with_other_kernels(__name__, built, tmp_path / "other-kernels")
    # The kernels did change the bytes: the motion synthesizer's matrix products go through OpenBLAS.
    assert comparison.columns["pairs.features"].differing > 0


def test_compare_tells_a_flipped_walkable_cell_inside_a_room(built, tmp_path, capsys):
    from pipelines.cli.main import main

    fingerprint = tmp_path / "loco.fingerprint.json"
    assert main(["fingerprint", str(built), "--out", str(fingerprint)]) == 0
    assert main(["compare", str(fingerprint), str(built)]) == 0
    assert main(["compare", str(built), str(built)]) == 0
    changed = tmp_path / "changed"
    shutil.copytree(built, changed)
    shard = max((changed / "rooms").glob("*.parquet"), key=lambda p: pq.read_metadata(p).num_rows)
    table = pq.read_table(shard)
    row = table.slice(0, 1).to_pylist()[0]
    walkable = np.asarray(row["walkable"], dtype=np.uint8).reshape(row["height"], row["width"])
    walkable[tuple(np.argwhere(ndimage.binary_erosion(walkable))[0])] = 0  # a cell with walkable neighbours
    cells = table.column("walkable").to_pylist()
    cells[0] = walkable.ravel().tolist()
    pq.write_table(table.set_column(table.schema.get_field_index("walkable"), table.schema.field("walkable"),
                                    pa.array(cells, table.schema.field("walkable").type)), shard)
    capsys.readouterr()
    assert main(["compare", str(built), str(changed)]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["problems"] == 1 and "not on a border of the reference mask" in report["first_problems"][0]
    # A fingerprint holds sums only: one cell is within a mask's allowed cells.
    assert main(["compare", str(fingerprint), str(changed)]) == 0


def test_inspect_draws_a_pair(built, tmp_path, capsys):
    from pipelines.cli.main import main

    sample_id = open_dataset(built).table("pairs", columns=["sample_id"]).column("sample_id")[0].as_py()
    data = ["--data", str(built.parent)]
    assert main(["inspect", "pair", sample_id, *data, "--out", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").stat().st_size > 10_000
    capsys.readouterr()
    assert main(["inspect", "pair", "nope", *data, "--out", str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err.strip().endswith("pairs: no row with sample_id='nope'")
