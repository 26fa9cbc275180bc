import numpy as np
import torch

from contract.dataset import open_dataset
from model.body.data import MIN_STD, BodyMotionDataset, ObjectInteractionDataset, body_collate, object_collate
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


def test_object_items_place_their_chair_in_the_canonical_frame(body_root):
    dataset = ObjectInteractionDataset(body_root / "sampaug", "train", 16)
    rows = {r["sample_id"]: r for r in open_dataset(body_root / "sampaug").table("interactions", "train").to_pylist()}
    batch = object_collate([dataset[0], dataset[1]])
    for b, sample_id in enumerate(batch["sample_ids"]):
        row = rows[sample_id]
        to_world = np.asarray(row["object_to_world"]).reshape(4, 4)
        assert dataset.model_ids[int(batch["chair_index"][b])] == row["model_id"]
        assert float(batch["chair_scale"][b]) == np.cbrt(abs(np.linalg.det(to_world[:3, :3]))).astype(np.float32)
        # The canonical joints through canonical_to_chair are the world joints in model space.
        motion = (dataset[int(b)]["motion"] * dataset.std + dataset.mean).numpy()
        joints = np.asarray(row["joints_world"]).reshape(row["num_frames"], 22, 3)
        model_space = joints @ np.linalg.inv(to_world)[:3, :3].T + np.linalg.inv(to_world)[:3, 3]
        matrix = batch["canonical_to_chair"][b].numpy()
        pelvis = motion[:, :3] @ matrix[:3, :3].T + matrix[:3, 3]
        np.testing.assert_allclose(pelvis, model_space[:, 0], atol=1e-3)
