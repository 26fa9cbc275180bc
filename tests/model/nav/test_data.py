import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch

from contract.dataset import open_dataset
from contract.errors import DatasetError
from model.core.config import FloorCropConfig
from model.core.data import StepBatchSampler, caption_index
from model.nav.data import NavPairDataset, collate
from model.nav.floormap import outside_distance
from model.synthetic import SyntheticConfig, write_synthetic_dataset


def test_batch_contract(nav_data):
    dataset = NavPairDataset(nav_data, "train", FloorCropConfig(size=32, resolution=0.25))
    items = [dataset[(i, 0)] for i in range(5)]
    batch = collate(items)
    lengths = torch.tensor([it["root"].shape[0] for it in items])
    assert batch["root"].shape == (5, int(lengths.max()), 5)
    assert torch.equal(batch["length"], lengths)
    assert torch.equal(batch["valid"].sum(1), lengths)
    assert batch["floor_map"].shape == (5, 1, 32, 32)
    assert len(batch["texts"]) == 5 and all(isinstance(t, str) for t in batch["texts"])
    # Padding is zero and the first frame is the normalised start pose.
    assert batch["root"][~batch["valid"]].abs().sum() == 0
    torch.testing.assert_close(batch["root"][:, 0], batch["start"])


def test_normalisation_uses_manifest_stats(nav_data):
    dataset = NavPairDataset(nav_data, "train")
    stats = open_dataset(nav_data).norm_stats("root")
    mean, std = stats.mean.astype(np.float32), stats.std.astype(np.float32)
    raw = dataset.pairs.roots[: dataset.pairs.lengths[0]]
    np.testing.assert_allclose(dataset[0]["root"].numpy(), (raw - mean) / std, rtol=1e-6)


def test_pad_to_fixed_length(nav_data):
    dataset = NavPairDataset(nav_data, "test")
    batch = collate([dataset[0], dataset[1]], pad_to=196)
    assert batch["root"].shape[1] == 196 and batch["valid"].shape == (2, 196)


def test_step_batch_sampler_is_a_function_of_step_and_splits_ranks():
    full = StepBatchSampler(10, 4, seed=3)
    resumed = StepBatchSampler(10, 4, seed=3, start_step=5)
    assert next(iter(resumed)) == full.batch(5)
    epoch0 = [i for step in range(2) for i, e in full.batch(step) if e == 0]
    assert len(set(epoch0)) == len(epoch0) == 8
    ranks = [StepBatchSampler(10, 5, seed=3, rank=r, world=2).batch(0) for r in range(2)]
    assert not {i for i, _ in ranks[0]} & {i for i, _ in ranks[1]}


def test_bucketed_batches_have_similar_lengths_and_cover_the_epoch():
    lengths = np.random.default_rng(0).integers(20, 200, size=100)
    plain = StepBatchSampler(100, 8, seed=1)
    bucketed = StepBatchSampler(100, 8, seed=1, lengths=lengths, bucket_batches=4)

    def spread(sampler, step):
        picked = lengths[[i for i, _ in sampler.batch(step)]]
        return picked.max() - picked.min()

    assert np.mean([spread(bucketed, s) for s in range(12)]) < 0.5 * np.mean([spread(plain, s) for s in range(12)])
    epoch0 = [i for step in range(12) for i, e in bucketed.batch(step)]
    assert len(set(epoch0)) == 96 and {e for step in range(12) for _, e in bucketed.batch(step)} == {0}
    assert bucketed.batch(12)[0][1] == 1  # the last incomplete batch (4 items) is dropped
    assert next(iter(StepBatchSampler(100, 8, 1, 5, lengths=lengths, bucket_batches=4))) == bucketed.batch(5)


def test_caption_choice_is_seeded():
    picks = [caption_index(0, "pair", epoch, 3) for epoch in range(30)]
    assert picks == [caption_index(0, "pair", epoch, 3) for epoch in range(30)]
    assert len(set(picks)) > 1


def test_long_clips_are_counted_not_silently_dropped(nav_data, caplog):
    dataset = NavPairDataset(nav_data, "train", max_frames=50)
    assert "skipped" in caplog.text and "num_frames outside" in caplog.text
    assert sum(dataset.skipped.values()) > 0
    assert len(dataset) + sum(dataset.skipped.values()) == 24
    assert int(dataset.pairs.lengths.max()) <= 50


def test_root_length_mismatch_names_the_shard(tmp_path):
    root = write_synthetic_dataset(tmp_path, SyntheticConfig(pairs_per_split=(4, 2, 2), shards_per_split=1))
    path = open_dataset(root).paths("pairs", "train")[0]
    table = pq.read_table(path)
    bad = table.column("root").to_pylist()
    bad[0] = bad[0][:-5]
    index = table.schema.get_field_index("root")
    pq.write_table(table.set_column(index, table.schema.field(index), pa.array(bad, pa.list_(pa.float32()))), path)
    with pytest.raises(DatasetError, match=f"{path.name}.*root has"):
        NavPairDataset(root, "train")


def test_missing_room_is_reported(tmp_path):
    root = write_synthetic_dataset(tmp_path, SyntheticConfig(pairs_per_split=(4, 2, 2)))
    rooms = open_dataset(root).paths("rooms")[0]
    table = pq.read_table(rooms)
    renamed = pa.array([f"other_{r}" for r in table.column("room_id").to_pylist()])
    index = table.schema.get_field_index("room_id")
    pq.write_table(table.set_column(index, table.schema.field(index), renamed), rooms)
    with pytest.raises(DatasetError, match="rooms table lacks"):
        NavPairDataset(root, "train", FloorCropConfig(size=16))


def test_crop_and_trajectory_share_coordinates(nav_data):
    cfg = FloorCropConfig(size=256, resolution=0.05, interpolation="nearest")
    dataset = NavPairDataset(nav_data, "train", cfg)
    table = pq.read_table(open_dataset(nav_data).paths("pairs", "train"), columns=["sample_id", "joints_world"])
    pelvis_world = {sid: np.asarray(j, dtype=np.float64).reshape(-1, 22, 3)[:, 0]
                    for sid, j in zip(table.column("sample_id").to_pylist(), table.column("joints_world").to_pylist())}
    agree = []
    for index in range(len(dataset)):
        room = dataset.rooms[dataset.pairs.room_keys[index]]
        world = pelvis_world[dataset.pairs.sample_ids[index]]
        cols = np.floor((world[:, 0] - room.origin_x) / room.resolution).astype(int)
        rows = np.floor((world[:, 2] - room.origin_z) / room.resolution).astype(int)
        inside = (rows >= 0) & (rows < room.walkable.shape[0]) & (cols >= 0) & (cols < room.walkable.shape[1])
        in_room = np.zeros(len(world))
        in_room[inside] = room.walkable.numpy()[rows[inside], cols[inside]]
        canonical = dataset.pairs.roots[dataset.pairs.offsets[index]: dataset.pairs.offsets[index + 1]][:, [0, 2]]
        crop = dataset.crop(index).numpy()
        c = np.floor((canonical[:, 0] - cfg.center_x + cfg.extent) / cfg.resolution).astype(int)
        r = np.floor((canonical[:, 1] - cfg.center_z + cfg.extent) / cfg.resolution).astype(int)
        agree.append(np.mean(crop[r, c] == in_room))
    # Cell boundaries may round differently after rotation; everything else must agree.
    assert np.mean(agree) > 0.97 and min(agree) > 0.8


def test_floor_distance_items_are_the_crops_outside_distance(nav_data):
    cfg = FloorCropConfig(size=32, resolution=0.25)
    dataset = NavPairDataset(nav_data, "train", cfg, floor_distance=True)
    batch = collate([dataset[i] for i in range(3)])
    assert batch["floor_distance"].shape == (3, 1, 32, 32)
    for i in range(3):
        expected = outside_distance(dataset.crop(i), cfg.resolution)
        torch.testing.assert_close(batch["floor_distance"][i, 0], expected, atol=2e-3, rtol=1e-3)
    assert "floor_distance" not in NavPairDataset(nav_data, "train", cfg)[0]
    with pytest.raises(ValueError, match="crop config"):
        NavPairDataset(nav_data, "train", floor_distance=True)
