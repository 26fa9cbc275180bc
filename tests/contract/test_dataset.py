import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from contract.dataset import dataset_dir, open_dataset
from contract.errors import DatasetError, SchemaVersionError
from pipelines.build.executor import ExecutorConfig, run_build
from tests.pipelines import fake_dataset

FAKE = fake_dataset.CONTRACT


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("manifest")
    (root / "ctl").mkdir()
    out = root / "out"
    run_build(fake_dataset.tasks(root / "ctl"), fake_dataset.build_shard, out, fake_dataset.spec(),
              ExecutorConfig(progress=False))
    return out


def _copy(built: Path, dst: Path, **manifest_changes) -> Path:
    shutil.copytree(built, dst)
    data = json.loads((dst / "manifest.json").read_text())
    (dst / "manifest.json").write_text(json.dumps({**data, **manifest_changes}))
    return dst


def test_manifest_lists_shards_in_order_and_stats_over_train_only(built):
    dataset = open_dataset(built, "fake", contract=FAKE)
    m = dataset.manifest
    assert [f.path for f in m.files("pairs", "train")] == [f"pairs/train-{i:05d}-of-00004.parquet" for i in range(4)]
    train = dataset.table("pairs", split="train")
    frames = np.concatenate([dataset.schema("pairs").array(row, "features") for row in train.to_pylist()])
    np.testing.assert_allclose(m.stats["features"].mean, frames.mean(axis=0), atol=1e-6)
    np.testing.assert_allclose(m.stats["features"].std, frames.std(axis=0), rtol=1e-6)
    assert m.stats["features"].count == len(frames)
    rejects = dataset.table("rejects")
    assert sum(n for split in m.rejects.values() for n in split.values()) == rejects.num_rows
    assert m.num_rows("pairs") + rejects.num_rows == 13
    assert m.field_docs["pairs"]["features"] == "features"


def test_tables_columns_splits_rows_and_errors(built):
    dataset = open_dataset(built, contract=FAKE)
    test = dataset.table("pairs", split="test", columns=["item_id"])
    assert test.column_names == ["item_id"] and test.column("item_id").to_pylist() == sorted(test["item_id"].to_pylist())
    first = test.column("item_id")[0].as_py()
    assert dataset.row("pairs", item_id=first)["item_id"] == first
    with pytest.raises(KeyError, match="no row with item_id='nope'"):
        dataset.row("pairs", item_id="nope")
    with pytest.raises(DatasetError, match="no split 'val'"):
        dataset.table("pairs", split="val")
    with pytest.raises(KeyError, match="no table 'nope'"):
        dataset.table("nope")
    with pytest.raises(DatasetError, match=r"manifest.json: dataset 'fake', expected one of \['loco3dfront'"):
        open_dataset(built)
    with pytest.raises(DatasetError, match="dataset 'fake', expected 'loco3dfront'"):
        open_dataset(built, "loco3dfront", contract=FAKE)


def test_an_older_schema_version_is_refused_naming_file_and_versions(built, tmp_path):
    copy = _copy(built, tmp_path / "old", schema_version="1.0")
    with pytest.raises(SchemaVersionError, match=r"old/manifest.json: written with schema version '1.0', this reader "
                                                 r"expects '2.0'; rebuild"):
        open_dataset(copy, contract=FAKE)
    # A shard of an older version under a current manifest: the shard is named.
    copy = _copy(built, tmp_path / "mixed")
    shard = copy / "pairs" / "test-00000-of-00001.parquet"
    table = pq.read_table(shard)
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, b"tesmo.schema_version": b"1.0"}), shard)
    with pytest.raises(SchemaVersionError, match=r"pairs/test-00000-of-00001.parquet: written with schema version "
                                                 r"'1.0', this reader expects '2.0'"):
        open_dataset(copy, contract=FAKE).table("pairs")
    # A newer minor version only adds columns: accepted.
    open_dataset(_copy(built, tmp_path / "newer", schema_version="2.7"), contract=FAKE)


def test_manifest_format_and_stats_are_checked(built, tmp_path):
    with pytest.raises(DatasetError, match="manifest_format 99"):
        open_dataset(_copy(built, tmp_path / "f", manifest_format=99), contract=FAKE)
    data = json.loads((built / "manifest.json").read_text())
    data["stats"]["features"]["std"] = [0.0, 1.0, 0.0]
    copy = _copy(built, tmp_path / "s", stats=data["stats"])
    with pytest.raises(DatasetError, match=r"features.*non-positive.*\[0, 2\]"):
        open_dataset(copy, contract=FAKE).norm_stats("features")
    with pytest.raises(DatasetError, match="no stats for 'root'"):
        open_dataset(copy, contract=FAKE).norm_stats("root")


def test_verify_finds_changed_and_missing_files(built, tmp_path):
    open_dataset(built, contract=FAKE, verify=True)
    copy = _copy(built, tmp_path / "copy")
    (copy / "pairs" / "train-00001-of-00004.parquet").write_bytes(b"changed")
    (copy / "rejects" / "test-00000-of-00001.parquet").unlink()
    with pytest.raises(DatasetError, match=r"(?s)pairs/train-00001-of-00004.parquet: sha256.*"
                                           r"rejects/test-00000-of-00001.parquet: missing"):
        open_dataset(copy, contract=FAKE, verify=True)


def test_missing_manifest_says_the_build_did_not_finish(tmp_path):
    with pytest.raises(DatasetError, match="no manifest; the build did not finish"):
        open_dataset(tmp_path)
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(DatasetError, match="not valid JSON"):
        open_dataset(tmp_path)


def test_empty_split_reads_as_empty_table_with_schema(tmp_path):
    (tmp_path / "ctl").mkdir()
    tasks = fake_dataset.tasks(tmp_path / "ctl", num_test=0)
    run_build(tasks, fake_dataset.build_shard, tmp_path / "out", fake_dataset.spec(), ExecutorConfig(progress=False))
    empty = open_dataset(tmp_path / "out", contract=FAKE).table("pairs", split="test")
    assert empty.num_rows == 0 and empty.column_names == ["item_id", "num_frames", "features"]


def test_dataset_dir_explains_a_missing_build_and_a_dataset_folder_given_as_data(built, tmp_path):
    assert dataset_dir(built.parent, "out") == built
    with pytest.raises(DatasetError, match=r"nowhere/loco3dfront: no manifest.json; run `make datasets`"):
        dataset_dir(tmp_path / "nowhere", "loco3dfront")
    with pytest.raises(DatasetError, match="is a dataset folder: pass the folder that holds it"):
        dataset_dir(built, "loco3dfront")


def test_source_folder_as_recorded_else_under_the_data_roots_sources(built, tmp_path):
    recorded = tmp_path / "elsewhere" / "3D-FUTURE-model"
    recorded.mkdir(parents=True)
    data = tmp_path / "data"
    data.mkdir()
    moved = _copy(built, data / "fake", extra={"future": str(recorded)})
    dataset = open_dataset(moved, contract=FAKE)
    assert dataset.source_folder("future") == recorded
    recorded.rmdir()  # the build's folder is gone: the copy under the data root's sources/ is used
    with pytest.raises(DatasetError, match="future folder .* is not there"):
        dataset.source_folder("future")
    (data / "sources" / "3D-FUTURE-model").mkdir(parents=True)
    assert dataset.source_folder("future") == data / "sources" / "3D-FUTURE-model"
    with pytest.raises(DatasetError, match="records no 'front' source folder"):
        dataset.source_folder("front")
