import numpy as np

from contract.dataset import open_dataset
from contract.tables import PAIRS, ROOMS
from motion.geometry import transform_points
from model.synthetic import SyntheticConfig, write_synthetic_dataset


def test_shards_follow_the_contract_and_hashes_match(tmp_path):
    root = write_synthetic_dataset(tmp_path, SyntheticConfig(pairs_per_split=(4, 2, 2)))
    dataset = open_dataset(root, "loco3dfront", verify=True)
    pairs = dataset.table("pairs", "train")
    assert pairs.column_names == PAIRS.names and pairs.num_rows == 4
    assert dataset.table("rooms").column_names == ROOMS.names
    row = pairs.slice(0, 1).to_pylist()[0]
    joints = PAIRS.array(row, "joints_world")
    root_ = PAIRS.array(row, "root")
    assert joints.shape == (row["num_frames"], 22, 3) and PAIRS.array(row, "features").shape == (row["num_frames"], 263)
    np.testing.assert_allclose(joints[:, 0], transform_points(PAIRS.array(row, "canonical_to_world"), root_[:, :3]),
                               atol=1e-5)
    assert row["start_root"] == row["root"][:5]


def test_same_seed_same_bytes(tmp_path):
    cfg = SyntheticConfig(pairs_per_split=(3, 1, 1), shards_per_split=1)
    a = open_dataset(write_synthetic_dataset(tmp_path / "a", cfg)).manifest.tables
    b = open_dataset(write_synthetic_dataset(tmp_path / "b", cfg)).manifest.tables
    assert [e.sha256 for e in a["pairs"]] == [e.sha256 for e in b["pairs"]]
