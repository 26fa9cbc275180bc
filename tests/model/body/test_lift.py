import numpy as np
import pytest
import torch

from contract.dataset import open_dataset
from contract.parquet import read_table_file, write_table_file
from contract.tables import BODY_SAMPLES, NAV_SAMPLES
from model.body.lift import lift, lift_to_parquet, lifting_known, lifting_request, root_channels, root_of_body
from model.body.sampling import BodySampleConfig
from model.body.trajectory_guidance import InpaintingConfig
from model.core.config import with_stage
from model.core.text import HashingTextEncoder
from motion.quality import off_skeleton_frames
from model.stages.train import train
from model.stages.trained import model_from_checkpoint
from motion.features import joints_to_features
from motion.geometry import transform_points
from motion.root import features_to_root, interaction_vector
from motion.synth.locomotion import synthesize_locomotion


def test_root_channels_are_the_features_a_root_was_recovered_from():
    for clip in ("000004", "000011"):  # a straight walk and a turning one
        features = joints_to_features(synthesize_locomotion(clip, 2).joints)
        channels = root_channels(features_to_root(features))
        np.testing.assert_allclose(channels[:-1], features[:-1, :4], atol=1e-5)
        np.testing.assert_allclose(channels[-1, :3], channels[-2, :3])
        known, mask = lifting_known(features_to_root(features))
        np.testing.assert_allclose(known[:-1, :9], interaction_vector(features)[:-1, :9], atol=1e-5)
        assert mask[:, :9].all() and not mask[:, 9:].any()
    with pytest.raises(ValueError, match="N >= 2"):
        root_channels(np.zeros((1, 5)))


@pytest.fixture(scope="module")
def body_checkpoint(body_root, tmp_path_factory):
    from tests.model.conftest import _tiny_config

    cfg = with_stage(_tiny_config(), "body-base")
    cfg.train.steps = 2
    return train(cfg, body_root, tmp_path_factory.mktemp("runs") / "body-base")


@pytest.mark.parametrize("foot_planting", [0.0, 300.0])
def test_lifting_puts_the_pelvis_on_the_trajectory(body_root, body_checkpoint, tmp_path, foot_planting):
    pairs = open_dataset(body_root / "loco3dfront").table("pairs", "test").to_pylist()[:2]
    trajectories = tmp_path / "nav.parquet"
    write_table_file(trajectories, [{"sample_id": p["sample_id"], "text": p["texts"][0], "num_frames": p["num_frames"],
                                     "root": p["root"], "root_predicted": p["root"]} for p in pairs], NAV_SAMPLES)
    out = lift_to_parquet(model_from_checkpoint(body_checkpoint), trajectories, body_root / "loco3dfront", tmp_path / "lift.parquet",
                          BodySampleConfig(sample_steps=3, foot_planting=foot_planting), HashingTextEncoder(384))
    rows = read_table_file(out, BODY_SAMPLES).to_pylist()
    assert [r["sample_id"] for r in rows] == [p["sample_id"] for p in pairs]
    for row, pair in zip(rows, pairs):
        root = BODY_SAMPLES.array(row, "root")
        joints = BODY_SAMPLES.array(row, "joints")
        assert joints.shape == (pair["num_frames"], 22, 3) and np.isfinite(joints).all()
        np.testing.assert_allclose(joints[:, 0], root[:, :3], atol=1e-5)
        c2w = np.asarray(pair["canonical_to_world"]).reshape(4, 4)
        np.testing.assert_allclose(BODY_SAMPLES.array(row, "joints_world"), transform_points(c2w, joints), atol=1e-4)
        assert not off_skeleton_frames(joints).any()  # the dataset's skeleton in every frame
        # The features are the body's: its pelvis height is the trajectory's.
        np.testing.assert_allclose(BODY_SAMPLES.array(row, "features")[:, 3], root[:, 1], atol=1e-4)


def test_lifting_refuses_other_checkpoints_and_is_seeded(body_root, body_checkpoint, tmp_path, make_config):
    trained = model_from_checkpoint(body_checkpoint)
    root = open_dataset(body_root / "loco3dfront").table("pairs", "test").to_pylist()[0]
    trajectory = NAV_SAMPLES.array({**root, "root_predicted": root["root"]}, "root")
    text = HashingTextEncoder(384)
    a = lift(trained, ["x"], ["walk"], [trajectory], BodySampleConfig(sample_steps=2, seed=3), text)[0]
    b = lift(trained, ["x"], ["walk"], [trajectory], BodySampleConfig(sample_steps=2, seed=3), text)[0]
    assert np.array_equal(a.joints, b.joints)
    nav_cfg = make_config("nav-base")
    nav_cfg.train.steps = 1
    nav = train(nav_cfg, body_root, tmp_path / "nav-base")
    with pytest.raises(ValueError, match="needs a body-base checkpoint"):
        lift(model_from_checkpoint(nav), ["x"], ["walk"], [trajectory], BodySampleConfig(), text)
    assert torch.is_tensor(trained.mean)


def _test_paths(body_root, count=2):
    pairs = open_dataset(body_root / "loco3dfront").table("pairs", "test").to_pylist()[:count]
    return ([p["sample_id"] for p in pairs], [p["texts"][0] for p in pairs],
            [NAV_SAMPLES.array({**p, "root_predicted": p["root"]}, "root") for p in pairs])


def _mean_miss(lifted, roots):
    return float(np.mean([np.linalg.norm(m.joints[:, 0] - r[:, :3], axis=-1).mean() for m, r in zip(lifted, roots)]))


def test_guided_lifting_follows_the_path_by_its_weight_and_stays_a_body(body_root, body_checkpoint):
    trained = model_from_checkpoint(body_checkpoint)
    ids, texts, roots = _test_paths(body_root)
    cfg, text = BodySampleConfig(sample_steps=3, foot_planting=300.0), HashingTextEncoder(384)
    misses = {}
    for weight in (0.0, 5.0, 1e4):
        lifted = lift(trained, ids, texts, roots, cfg, text, inpainting=InpaintingConfig("guide", weight))
        misses[weight] = _mean_miss(lifted, roots)
        for motion, root in zip(lifted, roots):
            assert motion.joints.shape == (len(root), 22, 3) and np.isfinite(motion.joints).all()
            assert not off_skeleton_frames(motion.joints).any()  # on the dataset's skeleton
            np.testing.assert_allclose(motion.root, root)  # the given trajectory is kept beside
            # The pelvis is the body's own, and `root_of_body` recovers it from the stored columns.
            np.testing.assert_allclose(root_of_body(motion.features, motion.joints), motion.body_root, atol=1e-4)
    assert misses[0.0] > misses[5.0] > misses[1e4]
    # A weight past n / 2 pulls every frame's pelvis onto the path at the last step: the body is
    # then on the skeleton around it, with its planted feet (not the network's) within the joints.
    assert misses[1e4] < 0.02


def test_impose_is_the_default_and_guide_imposes_nothing(body_root, body_checkpoint):
    trained = model_from_checkpoint(body_checkpoint)
    ids, texts, roots = _test_paths(body_root, 1)
    cfg, text = BodySampleConfig(sample_steps=2, seed=1), HashingTextEncoder(384)
    default = lift(trained, ids, texts, roots, cfg, text)[0]
    imposed = lift(trained, ids, texts, roots, cfg, text, inpainting=InpaintingConfig("impose"))[0]
    assert np.array_equal(default.joints, imposed.joints)
    np.testing.assert_allclose(imposed.joints[:, 0], roots[0][:, :3], atol=1e-5)
    free = lift(trained, ids, texts, roots, cfg, text, inpainting=InpaintingConfig("guide", 0.0))[0]
    assert np.abs(free.joints[:, 0] - roots[0][:, :3]).max() > 1e-3
    unconditioned = lift(trained, ids, texts, roots, cfg, text,
                         inpainting=InpaintingConfig("guide", 0.0, path_condition=False))[0]
    assert not np.array_equal(unconditioned.joints, free.joints)  # the path is the network's condition
    with pytest.raises(ValueError, match="unknown in-painting"):
        lift(trained, ids, texts, roots, cfg, text, inpainting=InpaintingConfig("blend"))


def test_a_lifting_request_fades_in_a_start_pose_on_the_first_frame_only():
    root = np.array([[0.0, 0.9, 0.1 * i, 1.0, 0.0] for i in range(4)], np.float32)
    start = np.arange(263, dtype=np.float32)
    request = lifting_request("x", "walk", root, start)
    plain_known, plain_mask = lifting_known(root)
    assert np.array_equal(request.mask, plain_mask)  # nothing more imposed, nothing more shown
    assert request.faded[0, 9:].all() and not request.faded[0, :9].any() and not request.faded[1:].any()
    np.testing.assert_array_equal(request.known[0, 9:], start[4:])  # the pose; the root channels stay the trajectory's
    np.testing.assert_array_equal(request.known[:, :9], plain_known[:, :9])
    assert request.held()[0].all() and lifting_request("x", "walk", root).faded is None
