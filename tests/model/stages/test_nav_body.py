"""The full-body navigation stage (Table 4's "full-body rep") on tiny procedural data."""

import csv

import numpy as np
import pytest
import torch

from contract.dataset import open_dataset
from contract.parquet import read_table_file
from contract.tables import BODY_SAMPLES
from model.core.checkpoint import load_checkpoint
from model.core.config import NAV_BODY_STEPS, RunConfig, preset, with_stage
from model.core.text import HashingTextEncoder
from model.nav.metrics import SplitEvaluator
from model.stages.nav_body import NavBodyDataset, nav_bodies_to_parquet, nav_body_collate, nav_body_condition
from model.stages.registry import needs_base_checkpoint, stage_datasets
from model.stages.train import train
from model.stages.trained import model_from_checkpoint
from motion.geometry import transform_points
from motion.quality import off_skeleton_frames


def test_the_small_preset_models_bodies_with_the_floor_map_branch():
    cfg = preset("small", "nav-body")
    assert cfg.denoiser.feature_dim == 268 and cfg.scene.branch == "controlnet"
    assert cfg.denoiser.frames_per_token == preset("small", "body-base").denoiser.frames_per_token == 2
    assert cfg.train.steps == NAV_BODY_STEPS and cfg.train.collision_weight > 0
    assert needs_base_checkpoint(cfg) and stage_datasets("nav-body") == ("loco3dfront",)


def test_the_dataset_is_each_pairs_body_in_its_room(nav_data):
    dataset = NavBodyDataset(nav_data, "test", preset("small", "nav-body").floor_crop, floor_distance=True)
    pairs = open_dataset(nav_data).table("pairs", "test", columns=["sample_id", "root", "features", "num_frames"])
    first = pairs.to_pylist()[0]
    item = dataset[0]
    assert item["sample_id"] == first["sample_id"] and item["floor_map"].shape == (128, 128)
    vectors = item["motion"] * dataset.std + dataset.mean
    root = np.asarray(first["root"]).reshape(-1, 5)
    np.testing.assert_allclose(vectors[:, :3], root[:, :3], atol=1e-5)
    np.testing.assert_allclose(vectors[:, 3], root[:, 4], atol=1e-5)  # sin, cos: the interaction layout
    np.testing.assert_allclose(vectors[:, 5:], np.asarray(first["features"]).reshape(-1, 263), atol=1e-4)
    batch = nav_body_collate([dataset[0], dataset[1]])
    cond = nav_body_condition(batch, torch.zeros(2, 8))
    length = int(batch["length"][0])
    assert cond["known_mask"][0, 0].all() and cond["known_mask"][0, length - 1, :5].all()
    assert cond["known_mask"][0].sum() == 268 + 5 and cond["floor_map"].shape == (2, 1, 128, 128)
    assert batch["floor_distance"].shape == (2, 1, 128, 128)


@pytest.fixture(scope="module")
def nav_body_run(body_root, tmp_path_factory):
    from tests.model.conftest import _tiny_config

    runs = tmp_path_factory.mktemp("runs")
    base = with_stage(_tiny_config("body-base"), "body-base")
    base.train.steps = 2
    train(base, body_root, runs / "body-base")
    cfg = _tiny_config("nav-body")
    cfg.train.steps = 3
    cfg.denoiser.dropout = 0.3  # ignored: the base checkpoint's denoiser config wins
    train(cfg, body_root, runs / "nav-body")  # finds the base at RUN/../body-base/last.pt
    return runs


def test_nav_body_trains_a_branch_on_the_frozen_body_base(nav_body_run):
    base = load_checkpoint(nav_body_run / "body-base" / "last.pt")
    saved = load_checkpoint(nav_body_run / "nav-body" / "last.pt")
    cfg = RunConfig.from_dict(saved["config"])
    assert cfg.stage == "nav-body" and cfg.denoiser == RunConfig.from_dict(base["config"]).denoiser
    assert torch.equal(saved["x0_mean"], base["x0_mean"])  # normalised as the base was
    for key in ("model", "ema"):
        for name, value in base["ema"].items():
            assert torch.equal(saved[key][f"base.{name}"], value), (key, name)
    assert saved["model"]["control.zero_linears.0.weight"].abs().sum() > 0
    with (nav_body_run / "nav-body" / "loss.csv").open() as f:
        header = csv.DictReader(f).fieldnames
    assert {"collision", "foot_contact", "joint_position", "bone_length"} <= set(header)


def test_sampling_imposes_the_start_pose_and_goal_and_scores_the_networks_own(body_root, nav_body_run, tmp_path):
    trained = model_from_checkpoint(nav_body_run / "nav-body" / "last.pt")
    out, bodies_out = tmp_path / "paths.parquet", tmp_path / "bodies.parquet"
    nav_bodies_to_parquet(trained, body_root / "loco3dfront", "test", out, bodies_out, limit=3, sample_steps=3,
                          text=HashingTextEncoder(384), foot_planting=300.0)
    evaluator = SplitEvaluator(body_root / "loco3dfront", "test")
    roots, predicted = evaluator.read_samples(out)
    bodies = read_table_file(bodies_out, BODY_SAMPLES).to_pylist()
    pairs = {p["sample_id"]: p for p in open_dataset(body_root / "loco3dfront").table("pairs", "test").to_pylist()}
    assert len(bodies) == 3 and [b["sample_id"] for b in bodies] == list(roots)
    for body in bodies:
        sid, pair = body["sample_id"], pairs[body["sample_id"]]
        joints = BODY_SAMPLES.array(body, "joints")
        # The synthetic pairs' features are zeros: the imposed start pose has every joint at the pelvis.
        assert not off_skeleton_frames(joints[1:]).any()
        np.testing.assert_allclose(BODY_SAMPLES.array(body, "root"), roots[sid], atol=1e-6)  # its own path
        np.testing.assert_allclose(joints[:, 0], roots[sid][:, :3], atol=1e-5)
        goal = np.asarray(pair["goal_root"])
        np.testing.assert_allclose(roots[sid][-1, [0, 1, 2]], goal[[0, 1, 2]], atol=1e-4)  # the imposed goal pelvis
        assert np.abs(predicted[sid][-1, [0, 2]] - goal[[0, 2]]).max() > 1e-4  # the network's own misses it
        np.testing.assert_allclose(roots[sid][0, :3], np.asarray(pair["start_root"])[:3], atol=1e-5)  # the start
        c2w = np.asarray(pair["canonical_to_world"]).reshape(4, 4)
        np.testing.assert_allclose(BODY_SAMPLES.array(body, "joints_world"), transform_points(c2w, joints), atol=1e-4)
    assert len(evaluator.score(roots, predicted)) == 3
    nav = tmp_path / "nav"
    with pytest.raises(ValueError, match="needs a nav-body checkpoint"):
        nav_bodies_to_parquet(model_from_checkpoint(nav_body_run / "body-base" / "last.pt"), body_root / "loco3dfront",
                              "test", nav / "a.parquet", nav / "b.parquet", limit=1, text=HashingTextEncoder(384))
