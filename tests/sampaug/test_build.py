"""The SAMP augmentation build end to end on tiny procedural takes and chairs."""

import dataclasses
import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from contract.dataset import open_dataset
from loco3dfront.meshes import RAW_MODEL_NAME, load_obj
from motion.features import features_to_joints
from motion.geometry import transform_points
from motion.mirror import mirror_caption, mirror_joints
from motion.proxy import BodyProxy
from motion.root import interaction_vector
from motion.synth.dataset import take_id
from pipelines.build.executor import ExecutorConfig
from pipelines.build.sampaug import build_sampaug
from sampaug.bps import bps_distances, object_center
from sampaug.build import CONTACT_REGIONS, SampAugBuildConfig, take_items
from sampaug.chairs import write_procedural_chairs
from sampaug.fitting import FitConfig
from sampaug.objects import placed_chair
from sampaug.segment import SegmentConfig
from sampaug.verify import verify_fit
from sampaug.watertight import make_watertight
from tests.helpers import sources
from tests.helpers.fingerprints import check_fingerprint
from tests.helpers.other_kernels import compare_with_other_kernels

QUIET = ExecutorConfig(progress=False)
FAST_FIT = dataclasses.replace(FitConfig(), iterations=20)


def write_sources(root: Path) -> dict[str, Path]:
    """The module's procedural takes and chairs under `root` (with broken seats)."""
    samp, future = root / "SAMP", root / "3D-FUTURE-model"
    sources.write_sitting_takes(samp, takes=3, seed=4)
    sources.write_walking_take(samp)
    write_procedural_chairs(future, count=12, seed=5)
    broken = sources.add_broken_seats(future)
    return {"samp": samp, "future": future, "broken": broken}


@pytest.fixture(scope="module")
def src(tmp_path_factory) -> dict:
    return write_sources(tmp_path_factory.mktemp("samp-sources"))


def _config(src, out: Path, **changes) -> SampAugBuildConfig:
    return SampAugBuildConfig(samp=str(src["samp"]), future=str(src["future"]), out=str(out), seed=2,
                       chairs_per_shard=5, chairs_per_group=6, min_fits_per_group=1, max_chairs_per_group=12,
                       sdf_resolution=40, bps_points=256, segments=SegmentConfig(per_take=4), fit=FAST_FIT,
                       **changes)


def build_dataset(src: dict, out: Path) -> None:
    """The module's build of `write_sources`' sources (`tests.helpers.other_kernels` runs both)."""
    build_sampaug(_config(src, out), QUIET)


@pytest.fixture(scope="module")
def built(src, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("aug") / "sampaug"
    build_dataset(src, out)
    return out


def _rows(out: Path, table: str) -> list[dict]:
    dataset = open_dataset(out)
    return [row for split in dataset.manifest.splits() for row in dataset.table(table, split).to_pylist()]


def _hashes(out: Path) -> dict[str, str]:
    return {str(p.relative_to(out)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(out.rglob("*.parquet"))}


def test_rows_have_the_contract_columns_and_consistent_frames(built):
    rows = _rows(built, "interactions")
    assert rows, "no samples were built"
    for row in rows:
        n = row["num_frames"]
        assert 39 <= n <= 195 and row["take_end_frame"] - row["take_start_frame"] == n + 1
        features = np.asarray(row["features"]).reshape(n, 263)
        joints = np.asarray(row["joints_world"]).reshape(n, 22, 3)
        to_world = np.asarray(row["canonical_to_world"]).reshape(4, 4)
        assert np.abs(transform_points(to_world, features_to_joints(features)) - joints).max() < 1e-4
        assert np.allclose(np.asarray(row["interaction"]).reshape(n, 268), interaction_vector(features), atol=1e-5)
        assert np.allclose(row["start_interaction"], np.asarray(row["interaction"])[:268])
        assert np.allclose(row["start_root"], np.asarray(row["root"])[:5])
        assert np.allclose(row["goal_root"], np.asarray(row["root"]).reshape(n, 5)[-1])
        assert row["seated_frames"] and max(row["seated_frames"]) < n
        assert len(row["bps_object"]) == 256 and len(row["texts"]) >= 1
        assert row["segment_type"] in ("walk_then_sit", "stand_up_then_sit", "stand_up_from_sitting", "walk_from_sitting")


def test_every_fit_passes_the_independent_check_from_the_stored_row(built):
    """Reload raw_model.obj by model_id, made watertight as the build and the metrics make it (a
    procedural chair may come with holes a downward ray falls through), place it by
    object_to_world, check the stored joints (open3d exact signed distance + downward ray), for
    originals and mirrors alike."""
    manifest = json.loads((built / "manifest.json").read_text())
    proxy = BodyProxy.default()
    masks = {name: proxy.region_mask(name) for name in CONTACT_REGIONS}
    checked = {False: 0, True: 0}
    for row in _rows(built, "interactions"):
        joints = np.asarray(row["joints_world"], dtype=np.float64).reshape(row["num_frames"], 22, 3)
        seated = joints[row["seated_frames"]]
        transform = np.asarray(row["object_to_world"]).reshape(4, 4)
        path = Path(manifest["extra"]["future"]) / row["model_id"] / RAW_MODEL_NAME
        mesh = make_watertight(load_obj(path), path)
        report = verify_fit(mesh, transform, proxy.pose(seated), masks, seated[:, 0])
        assert report.ok, (row["sample_id"], report)
        assert (np.linalg.det(transform[:3, :3]) < 0) == row["mirrored"]
        checked[row["mirrored"]] += 1
    assert checked[False] == checked[True] > 0


def test_mirrored_rows_mirror_motion_captions_and_chair(built):
    rows = {row["sample_id"]: row for row in _rows(built, "interactions")}
    originals = [r for r in rows.values() if not r["mirrored"]]
    for row in originals:
        twin = rows["M" + row["sample_id"]]
        n = row["num_frames"]
        assert twin["model_id"] == row["model_id"] and twin["split"] == row["split"]
        assert np.allclose(np.asarray(twin["joints_world"]).reshape(n, 22, 3),
                           mirror_joints(np.asarray(row["joints_world"]).reshape(n, 22, 3)), atol=1e-5)
        assert twin["texts"] == [mirror_caption(t) for t in row["texts"]]
        flip = np.diag([-1.0, 1.0, 1.0, 1.0])
        assert np.allclose(np.asarray(twin["object_to_world"]).reshape(4, 4),
                           flip @ np.asarray(row["object_to_world"]).reshape(4, 4))


def test_bps_is_the_manifest_basis_around_the_chair_in_the_canonical_frame(built):
    manifest = json.loads((built / "manifest.json").read_text())
    basis = np.asarray(manifest["extra"]["bps"]["basis"])
    assert basis.shape == (256, 3) and np.linalg.norm(basis, axis=1).max() <= 1.0
    row = _rows(built, "interactions")[1]
    to_canonical = np.linalg.inv(np.asarray(row["canonical_to_world"]).reshape(4, 4))
    mesh = placed_chair(manifest["extra"]["future"], row["model_id"],
                        to_canonical @ np.asarray(row["object_to_world"]).reshape(4, 4))
    assert np.allclose(row["bps_center"], object_center(mesh), atol=1e-6)
    assert np.allclose(row["bps_object"], bps_distances(basis, mesh), atol=1e-4)


def test_splits_by_take_and_by_chair(built):
    rows = _rows(built, "interactions")
    chairs = {r["model_id"]: r["split"] for r in _rows(built, "chairs")}
    takes: dict[str, set] = {}
    for row in rows:
        takes.setdefault(row["take_id"], set()).add(row["split"])
        assert chairs[row["model_id"]] == row["split"]
    assert all(len(s) == 1 for s in takes.values())


def test_bad_chairs_and_takes_are_counted_with_reasons(built, src):
    chairs = {r["model_id"]: r for r in _rows(built, "chairs")}
    assert chairs[src["broken"]["repairable"]]["repair"] != "none"
    chair_rejects = {r["item"]: r for r in _rows(built, "chair_rejects")}
    assert chair_rejects[src["broken"]["broken"]]["reason"] == "chair_rejected"
    assert "watertight" in chair_rejects[src["broken"]["broken"]]["details"] or \
        "degenerate" in chair_rejects[src["broken"]["broken"]]["details"]
    rejects = {r["item"]: r for r in _rows(built, "rejects")}
    assert rejects["walk-only.bvh"]["reason"] == "no_sitting"
    manifest = open_dataset(built).manifest
    totals = {}
    for split_rejects in manifest.rejects.values():
        for reason, count in split_rejects.items():
            totals[reason] = totals.get(reason, 0) + count
    assert totals["no_sitting"] == 1 and totals["chair_rejected"] >= 1
    fit_rejects = [r for r in rejects.values() if r["reason"] == "fit_rejected"]
    assert all("mean_contact_distance" in json.loads(r["details"])["losses"] for r in fit_rejects)
    assert (built / "config.json").is_file()


def test_the_default_test_split_is_the_tesmo_test_takes_the_source_holds(built):
    """The procedural takes are named as SAMP's; the third is TeSMo's test take chair_mo019."""
    manifest = open_dataset(built).manifest
    assert manifest.extra["splits"]["rule"] == "tesmo_test_takes"
    assert manifest.extra["splits"]["test_takes"] == ["chair_mo019"] and manifest.counts["test"]["takes"] == 1
    # The tiny test split's one chair may fit no segment: its segments are then test rejects.
    dataset = open_dataset(built)
    for split in ("train", "val", "test"):
        items = [r["take_id"] for r in dataset.table("interactions", split).to_pylist()]
        items += [r["item"] for r in dataset.table("rejects", split).to_pylist()]
        assert any(i.startswith("chair_mo019") for i in items) == (split == "test"), (split, items)


def test_label_and_annotation_files_take_precedence(built, src, tmp_path):
    """The synthesizer's sidecars are valid label files; an annotation file names captions."""
    labels = tmp_path / "labels"
    labels.mkdir()
    for sidecar in Path(src["samp"]).glob("*.json"):
        shutil.copy(sidecar, labels / sidecar.name)
    first_two = (take_id(0), take_id(1))
    segment_ids = sorted({r["segment_id"] for r in _rows(built, "interactions") if r["take_id"] in first_two})[:2]
    annotations = tmp_path / "captions.json"
    annotations.write_text(json.dumps({sid: ["a person sits on the left of a bench"] for sid in segment_ids}))
    out = tmp_path / "labelled"
    config = dataclasses.replace(_config(src, out), labels=str(labels), annotations=str(annotations), max_takes=2)
    manifest = build_sampaug(config, QUIET)
    counts: dict[str, int] = {}
    for split in manifest.counts.values():
        for key, value in split.items():
            counts[key] = counts.get(key, 0) + value
    assert counts.get("takes_labelled") == 2
    rows = _rows(out, "interactions")
    annotated = [r for r in rows if r["segment_id"] in segment_ids]
    assert annotated, "labelled phases within 0.25 s of the detected ones should cut the same segments"
    for row in annotated:
        expected = "a person sits on the right of a bench" if row["mirrored"] else "a person sits on the left of a bench"
        assert row["texts"] == [expected]


@pytest.mark.ray
def test_ray_backend_with_two_workers_writes_the_same_bytes(built, src, tmp_path):
    out = tmp_path / "ray" / "sampaug"
    build_sampaug(_config(src, out), ExecutorConfig(backend="ray", workers=2, progress=False))
    assert _hashes(out) == _hashes(built)


def test_the_build_is_the_committed_fingerprint(built):
    """On any machine: counts exact, floats and rasters within contract.compare's tolerances."""
    assert check_fingerprint(built, "sampaug") == []


def test_other_cpu_kernels_write_the_same_sources_and_build_within_the_tolerances(built, tmp_path):
    comparison = compare_with_other_kernels(__name__, built, tmp_path / "other-kernels")
    # The kernels did change the bytes: the chair fits run in torch, the features through OpenBLAS.
    assert comparison.columns["interactions.fit_yaw"].differing + comparison.columns["interactions.features"].differing


def test_resume_rebuilds_a_lost_shard_to_the_same_bytes(built, src):
    """The build loses its largest interactions shard and its marker; the rerun redoes only
    that shard (same seed, same bytes) and leaves the others untouched. (Last: it rewrites
    the module's build in place.)"""
    before = _hashes(built)
    victim = max((built / "interactions").glob("*.parquet"), key=lambda p: p.stat().st_size)
    untouched = {p: p.stat().st_mtime_ns for p in (built / "interactions").glob("*.parquet") if p != victim}
    victim.unlink()
    (built / "_complete" / "interactions" / victim.name.replace(".parquet", ".json")).unlink()
    build_sampaug(_config(src, built), QUIET)
    assert _hashes(built) == before
    assert all(p.stat().st_mtime_ns == t for p, t in untouched.items())


def test_inspect_draws_a_sample(built, tmp_path, capsys):
    from pipelines.cli.main import main

    sample_id = _rows(built, "interactions")[0]["sample_id"]
    data = ["--data", str(built.parent)]
    assert main(["inspect", "sample", sample_id, *data, "--out", str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").stat().st_size > 10_000
    capsys.readouterr()
    assert main(["inspect", "sample", "no-such-sample", *data, "--out", str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err.strip().endswith("interactions: no row with sample_id='no-such-sample'")


def test_one_file_per_take_when_samp_ships_bvh_and_pickle(tmp_path):
    for name in ("chair_mo001.bvh", "chair_mo001_stageII.pkl", "chair_mo002.bvh"):
        (tmp_path / name).write_bytes(b"")
    config = SampAugBuildConfig(samp=str(tmp_path), future="unused", out="unused")
    items, alternates, _ = take_items(config)
    assert sorted(sum(items.values(), [])) == ["chair_mo001.bvh", "chair_mo002.bvh"] and alternates == 1
    items, _, _ = take_items(dataclasses.replace(config, smplx_model="/models/smplx"))
    assert sorted(sum(items.values(), [])) == ["chair_mo001_stageII.pkl", "chair_mo002.bvh"]
