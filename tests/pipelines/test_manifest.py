import json
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipelines.executor import ExecutorConfig, run_build
from pipelines.manifest import (
    SchemaVersionError,
    config_hash,
    open_dataset,
    read_table,
    to_jsonable,
    verify_dataset,
)
from tests.pipelines import fake_dataset


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("manifest")
    (root / "ctl").mkdir()
    out = root / "out"
    run_build(fake_dataset.tasks(root / "ctl"), fake_dataset.build_shard, out, fake_dataset.spec(),
              ExecutorConfig(progress=False))
    return out


def test_manifest_lists_shards_in_order_and_stats_over_train_only(built):
    m = open_dataset(built, schema_version="1.3")
    assert [f.path for f in m.files("pairs", "train")] == [
        f"pairs/train-{i:05d}-of-00004.parquet" for i in range(4)
    ]
    train = read_table(built, "pairs", split="train")
    frames = np.concatenate([np.asarray(v, dtype=np.float64).reshape(-1, 3) for v in train["features"].to_pylist()])
    np.testing.assert_allclose(m.stats["features"].mean, frames.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(m.stats["features"].std, frames.std(axis=0), rtol=1e-12)
    assert m.stats["features"].count == len(frames)
    rejects = read_table(built, "rejects")
    assert sum(n for split in m.rejects.values() for n in split.values()) == rejects.num_rows
    assert m.num_rows("pairs") + rejects.num_rows == 13


def test_read_table_columns_splits_and_errors(built):
    test = read_table(built, "pairs", split="test", columns=["item_id"])
    assert test.column_names == ["item_id"] and test.column("item_id").to_pylist() == sorted(test["item_id"].to_pylist())
    with pytest.raises(KeyError, match="no split 'val'"):
        read_table(built, "pairs", split="val")
    with pytest.raises(KeyError, match="no table 'nope'"):
        read_table(built, "nope")


def test_schema_version_mismatch_is_a_clear_error(built):
    with pytest.raises(SchemaVersionError, match=r"manifest.json.*'1.0', expected '2.0'"):
        open_dataset(built, schema_version="2.0")


def test_manifest_format_and_shard_version_are_checked(built, tmp_path):
    data = json.loads((built / "manifest.json").read_text())
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / "manifest.json").write_text(json.dumps({**data, "manifest_format": 99}))
    with pytest.raises(SchemaVersionError, match="manifest_format 99"):
        open_dataset(copy)
    (copy / "manifest.json").write_text(json.dumps({**data, "schema_version": "1.9"}))
    (copy / "pairs").mkdir()
    for f in data["tables"]["pairs"]:
        (copy / f["path"]).write_bytes((built / f["path"]).read_bytes())
    with pytest.raises(SchemaVersionError, match=r"pairs/test-00000-of-00001.parquet: schema_version '1.0'"):
        read_table(copy, "pairs")


def test_verify_dataset_finds_changed_and_missing_files(built, tmp_path):
    verify_dataset(built)
    copy = tmp_path / "copy"
    for path in built.rglob("*"):
        if path.is_file():
            (copy / path.relative_to(built)).parent.mkdir(parents=True, exist_ok=True)
            (copy / path.relative_to(built)).write_bytes(path.read_bytes())
    (copy / "pairs" / "train-00001-of-00004.parquet").write_bytes(b"changed")
    (copy / "rejects" / "test-00000-of-00001.parquet").unlink()
    with pytest.raises(ValueError, match=r"(?s)pairs/train-00001-of-00004.parquet: sha256.*rejects/test-00000-of-00001.parquet: missing"):
        verify_dataset(copy)


def test_missing_manifest_says_the_build_did_not_finish(tmp_path):
    with pytest.raises(FileNotFoundError, match="did not finish"):
        open_dataset(tmp_path)


def test_empty_split_reads_as_empty_table_with_schema(tmp_path):
    (tmp_path / "ctl").mkdir()
    tasks = fake_dataset.tasks(tmp_path / "ctl", num_test=0)
    run_build(tasks, fake_dataset.build_shard, tmp_path / "out", fake_dataset.spec(), ExecutorConfig(progress=False))
    empty = read_table(tmp_path / "out", "pairs", split="test")
    assert empty.num_rows == 0 and empty.column_names == ["item_id", "num_frames", "features"]
    assert pq.read_schema(tmp_path / "out" / "pairs" / "test-00000-of-00001.parquet").metadata


class Mode(Enum):
    FAST = "fast"


@dataclass(frozen=True)
class Inner:
    path: Path
    weights: tuple[float, ...]


@dataclass(frozen=True)
class Outer:
    inner: Inner
    mode: Mode
    count: np.int64


def test_config_to_json_and_hash():
    cfg = Outer(Inner(Path("/a/b"), (1.0, 2.5)), Mode.FAST, np.int64(3))
    assert to_jsonable(cfg) == {"inner": {"path": "/a/b", "weights": [1.0, 2.5]}, "mode": "fast", "count": 3}
    assert config_hash(cfg) == config_hash(Outer(Inner(Path("/a/b"), (1.0, 2.5)), Mode.FAST, np.int64(3)))
    assert config_hash(cfg) != config_hash(Outer(Inner(Path("/a/b"), (1.0, 2.6)), Mode.FAST, np.int64(3)))
    with pytest.raises(TypeError, match="object"):
        to_jsonable(object())
