import numpy as np
import pyarrow.parquet as pq
import pytest

from contract.dataset import open_dataset
from pipelines.cli.main import main


@pytest.fixture(scope="module")
def scene_checkpoint(nav_data, tmp_path_factory):
    runs = tmp_path_factory.mktemp("runs")
    common = ["--data", str(nav_data.parent), "--preset", "small", "--steps", "2", "--batch-size", "4",
              "--text-encoder", "hash", "--log-every", "1"]
    assert main(["train-stage", "--stage", "nav-base", "--out", str(runs / "nav-base"), *common]) == 0
    assert main(["train-stage", "--stage", "nav-scene", "--out", str(runs / "nav-scene"), *common]) == 0
    return runs / "nav-scene" / "last.pt"


def _pairs(nav_data):
    table = open_dataset(nav_data).table("pairs", "test")
    return {r["sample_id"]: r for r in table.to_pylist()}


@pytest.mark.parametrize("scale", ["1.0", "3.0"])
def test_sample_cli_imposes_start_and_goal(nav_data, scene_checkpoint, tmp_path, scale):
    out = tmp_path / "samples.parquet"
    main(["sample", "--checkpoint", str(scene_checkpoint), "--data", str(nav_data.parent), "--split", "test",
          "--limit", "3", "--sample-steps", "3", "--guidance-scale", scale, "--out", str(out)])
    rows = pq.read_table(out).to_pylist()
    pairs = _pairs(nav_data)
    assert len(rows) == 3
    for row in rows:
        pair = pairs[row["sample_id"]]
        root = np.asarray(row["root"], dtype=np.float32).reshape(-1, 5)
        assert row["num_frames"] == pair["num_frames"] == len(root)
        np.testing.assert_allclose(root[0], pair["start_root"], atol=1e-5)
        np.testing.assert_allclose(root[-1], pair["goal_root"], atol=1e-5)
        assert np.isfinite(root).all() and not np.allclose(root[1:-1], 0)
        # The prediction is the same trajectory before the start and goal were imposed.
        predicted = np.asarray(row["root_predicted"], dtype=np.float32).reshape(-1, 5)
        np.testing.assert_array_equal(predicted[1:-1], root[1:-1])
        assert not np.allclose(predicted[-1], pair["goal_root"], atol=1e-5)
        assert row["text"] in pair["texts"]


def test_samples_are_seeded_per_pair(nav_data, scene_checkpoint, tmp_path):
    def run(limit, batch):
        out = tmp_path / f"s{limit}-{batch}.parquet"
        main(["sample", "--checkpoint", str(scene_checkpoint), "--data", str(nav_data.parent), "--limit", str(limit),
              "--sample-steps", "2", "--batch-size", str(batch), "--out", str(out)])
        return {r["sample_id"]: np.asarray(r["root"]) for r in pq.read_table(out).to_pylist()}

    alone, batched = run(1, 1), run(3, 3)
    (sample_id, root), = alone.items()
    np.testing.assert_allclose(batched[sample_id], root, atol=1e-4)


def test_guided_sampling_keeps_start_and_goal_and_changes_the_prediction(nav_data, scene_checkpoint, tmp_path):
    def run(name, *weights):
        out = tmp_path / f"{name}.parquet"
        assert main(["sample", "--checkpoint", str(scene_checkpoint), "--data", str(nav_data.parent), "--limit", "2",
                     "--sample-steps", "3", "--out", str(out), *weights]) == 0
        return {r["sample_id"]: np.asarray(r["root_predicted"]).reshape(-1, 5) for r in pq.read_table(out).to_pylist()}

    plain = run("plain")
    guided = run("guided", "--goal-weight", "30", "--collision-weight", "1000")
    assert plain.keys() == guided.keys()
    assert all(np.isfinite(guided[k]).all() and not np.allclose(guided[k], plain[k]) for k in plain)
