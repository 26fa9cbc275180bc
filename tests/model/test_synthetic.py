import hashlib

import pyarrow.parquet as pq

from model.shards import read_manifest
from model.synthetic import SyntheticConfig, write_synthetic_dataset

PAIR_CONTRACT = {"sample_id", "motion_id", "room_id", "mirrored", "split", "texts", "fps", "num_frames",
                 "joints_world", "root", "features", "canonical_to_world", "start_pose", "goal_pose"}
ROOM_CONTRACT = {"room_id", "mirrored", "resolution", "origin_x", "origin_z", "height", "width", "walkable",
                 "signed_distance", "height_min", "height_max", "house_path", "instance_id"}


def test_shards_follow_the_contract_and_hashes_match(tmp_path):
    root = write_synthetic_dataset(tmp_path, SyntheticConfig(pairs_per_split=(4, 2, 2)))
    manifest = read_manifest(root)
    pairs = pq.read_table(manifest.shard_paths("pairs", "train"))
    assert set(pairs.column_names) == PAIR_CONTRACT and pairs.num_rows == 4
    assert set(pq.read_table(manifest.shard_paths("rooms")).column_names) == ROOM_CONTRACT
    for entry in manifest.tables["pairs"]:
        assert hashlib.sha256((root / entry["path"]).read_bytes()).hexdigest() == entry["sha256"]
    row = pairs.slice(0, 1).to_pylist()[0]
    assert len(row["joints_world"]) == row["num_frames"] * 66
    assert len(row["features"]) == (row["num_frames"] - 1) * 263
    assert row["start_pose"] == row["root"][:5]


def test_same_seed_same_bytes(tmp_path):
    cfg = SyntheticConfig(pairs_per_split=(3, 1, 1), shards_per_split=1)
    a = read_manifest(write_synthetic_dataset(tmp_path / "a", cfg)).tables
    b = read_manifest(write_synthetic_dataset(tmp_path / "b", cfg)).tables
    assert [e["sha256"] for e in a["pairs"]] == [e["sha256"] for e in b["pairs"]]
