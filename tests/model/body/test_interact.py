import numpy as np
import torch
import pytest

from contract.dataset import open_dataset
from contract.parquet import read_table_file
from contract.tables import INTERACTION_SAMPLES, INTERACTIONS
from model.body.joints import interaction_to_joints
from model.body.interact import interaction_guidance, interaction_request, interactions_to_parquet, placed_chairs
from model.body.sampling import BodySampleConfig
from model.core.config import with_stage
from model.core.text import HashingTextEncoder
from motion.quality import off_skeleton_frames
from model.stages.train import train
from model.stages.trained import model_from_checkpoint


@pytest.fixture(scope="module")
def object_checkpoint(body_root, tmp_path_factory):
    from tests.model.conftest import _tiny_config

    runs = tmp_path_factory.mktemp("runs")
    base = with_stage(_tiny_config(), "body-base")
    base.train.steps = 1
    train(base, body_root, runs / "body-base")
    cfg = with_stage(_tiny_config(), "body-object")
    cfg.object.basis_points, cfg.object.hidden_dim, cfg.train.steps = 16, 16, 1
    return train(cfg, body_root, runs / "body-object")


def test_interactions_start_at_the_start_pose_and_end_on_the_goal_pelvis(body_root, object_checkpoint, tmp_path):
    out = interactions_to_parquet(model_from_checkpoint(object_checkpoint), body_root / "sampaug", "test",
                                  tmp_path / "i.parquet", BodySampleConfig(sample_steps=3), limit=2,
                                  text_encoder=HashingTextEncoder(384))
    samples = read_table_file(out, INTERACTION_SAMPLES).to_pylist()
    rows = {r["sample_id"]: r for r in open_dataset(body_root / "sampaug").table("interactions", "test").to_pylist()}
    assert len(samples) == 2
    for sample in samples:
        row = rows[sample["sample_id"]]
        root = INTERACTION_SAMPLES.array(sample, "root")
        np.testing.assert_allclose(root[0], INTERACTIONS.array(row, "start_root"), atol=1e-4)
        # The goal pelvis is imposed; the heading is the one the body's features turn by.
        np.testing.assert_allclose(root[-1, :3], INTERACTIONS.array(row, "goal_root")[:3], atol=1e-4)
        np.testing.assert_allclose(np.hypot(root[:, 3], root[:, 4]), 1.0, atol=1e-5)
        start = interaction_to_joints(torch.from_numpy(INTERACTIONS.array(row, "start_interaction"))).numpy()
        np.testing.assert_allclose(INTERACTION_SAMPLES.array(sample, "joints")[0], start, atol=1e-3)
        assert sample["model_id"] == row["model_id"]
        np.testing.assert_allclose(INTERACTION_SAMPLES.array(sample, "joints")[:, 0], root[:, :3], atol=1e-5)
        assert not off_skeleton_frames(INTERACTION_SAMPLES.array(sample, "joints")).any()
        assert off_skeleton_frames(INTERACTION_SAMPLES.array(sample, "joints_network")).any()  # a 1-step network's


def test_guided_interactions_keep_their_constraints_and_change_the_motion(body_root, object_checkpoint, tmp_path):
    def run(name, **weights):
        out = interactions_to_parquet(model_from_checkpoint(object_checkpoint), body_root / "sampaug", "test",
                                      tmp_path / f"{name}.parquet", BodySampleConfig(sample_steps=3), limit=2,
                                      text_encoder=HashingTextEncoder(384), **weights)
        return {s["sample_id"]: INTERACTION_SAMPLES.array(s, "root") for s in read_table_file(out, INTERACTION_SAMPLES).to_pylist()}

    plain, guided = run("plain"), run("guided", goal_weight=1000.0, penetration_weight=10.0)
    for sample_id, root in guided.items():
        assert np.isfinite(root).all()
        np.testing.assert_allclose(root[[0, -1], :3], plain[sample_id][[0, -1], :3], atol=1e-4)  # imposed pelvis
        assert not np.allclose(root[1:-1], plain[sample_id][1:-1])


def test_the_goal_is_guided_through_the_denoiser_and_the_penetration_on_x0(body_root):
    source = open_dataset(body_root / "sampaug")
    rows = source.table("interactions", "test").to_pylist()[:2]
    chairs = placed_chairs(rows, source.manifest.extra["future"])
    terms = interaction_guidance(rows, 100.0, 10.0, chairs)([interaction_request(r, None) for r in rows], 40)
    assert [(t.weight, t.through_network) for t in terms] == [(100.0, True), (10.0, False)]
    assert [t.weight for t in interaction_guidance(rows, 100.0, 0.0, chairs)([interaction_request(rows[0], None)], 40)] \
        == [100.0]
