import numpy as np
import torch

from contract.dataset import open_dataset
from model.body_data import MIN_STD, BodyMotionDataset, body_collate
from motion.root import interaction_vector


def test_one_motion_per_loco3dfront_motion_and_every_sitting_segment(body_root):
    dataset = BodyMotionDataset(body_root / "loco3dfront", body_root / "sampaug", "train")
    sources = dataset.motions.sources
    pairs = open_dataset(body_root / "loco3dfront").table("pairs", "train", columns=["motion_id"])
    assert sources.count("loco3dfront") == len(set(pairs.column("motion_id").to_pylist()))
    assert sources.count("sampaug") == 8
    item = dataset[(0, 3)]
    assert item["motion"].shape == (dataset.lengths[0], 268)
    assert torch.all(dataset.std >= MIN_STD)


def test_vectors_are_the_interaction_vectors_of_the_rows(body_root):
    dataset = BodyMotionDataset(None, body_root / "sampaug", "train")
    row = open_dataset(body_root / "sampaug").table("interactions", "train").slice(0, 1).to_pylist()[0]
    features = np.asarray(row["features"], dtype=np.float32).reshape(row["num_frames"], 263)
    motion = dataset[0]["motion"] * dataset.std + dataset.mean
    np.testing.assert_allclose(motion.numpy(), interaction_vector(features), atol=1e-4)
    batch = body_collate([dataset[0], dataset[1]], pad_to=200)
    assert batch["motion"].shape == (2, 200, 268) and batch["valid"].sum() == sum(dataset.lengths[:2])
