import numpy as np
import pyarrow as pa

from contract.manifest import shard_relpath
from contract.parquet import write_table_file
from contract.schema import Column, TableSchema
from pipelines.build.markers import ShardMarker, TableFile, marker_path, read_valid_marker, write_marker
from pipelines.build.stats import RunningStats

TABLE = TableSchema("d", "pairs", "items", (Column("item_id", pa.string(), "id"),))


def test_marker_valid_only_for_same_plan_and_unchanged_files(tmp_path):
    relpath = shard_relpath("pairs", "train", 0, 2)
    rows, digest = write_table_file(tmp_path / relpath, {"item_id": ["a", "b", "c"]}, TABLE)
    stats = {"values": RunningStats.from_samples(np.ones((2, 2)))}
    marker = ShardMarker("plan-a", "train", 0, 2, 3, {"pairs": TableFile(relpath, rows, digest)}, {"kept": 3},
                         {"bad": 1}, stats)
    write_marker(tmp_path, marker)
    back = read_valid_marker(tmp_path, "train", 0, 2, "plan-a")
    assert back is not None and back.to_json() == marker.to_json()
    assert read_valid_marker(tmp_path, "train", 0, 2, "plan-b") is None
    assert read_valid_marker(tmp_path, "train", 1, 2, "plan-a") is None
    (tmp_path / relpath).write_bytes(b"corrupt")
    assert read_valid_marker(tmp_path, "train", 0, 2, "plan-a") is None
    marker_path(tmp_path, "train", 0, 2).write_text("{not json")
    assert read_valid_marker(tmp_path, "train", 0, 2, "plan-a") is None
