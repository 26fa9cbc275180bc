"""Training the text-motion evaluator: the filtered InfoNCE, the feature statistics, learning a
pairing, and a run folder on tiny procedural datasets that `load_evaluator` reads back."""

import json

import numpy as np
import pytest
import torch

from contract.errors import DatasetError
from contract.manifest import NormStats
from model.core.text import CachedTextEncoder, HashingTextEncoder
from model.evaluator.metrics import score_samples
from model.evaluator.net import EvaluatorConfig, EvaluatorNetConfig, EvaluatorTrainConfig, load_evaluator
from model.evaluator.train import (
    CaptionedMotions,
    EvaluatorTrainer,
    filtered_info_nce,
    pooled_stats,
    read_captioned_motions,
    text_to_motion_retrieval,
    train_evaluator,
)
from model.synthetic import SyntheticConfig, write_synthetic_dataset, write_synthetic_interactions


def _tiny(steps: int) -> EvaluatorConfig:
    return EvaluatorConfig(
        EvaluatorNetConfig(latent_dim=16, model_dim=32, num_layers=1, num_heads=2, ff_dim=64, text_hidden=64,
                           dropout=0.0, max_frames=80),
        EvaluatorTrainConfig(steps=steps, batch_size=32, lr=3e-3, warmup_steps=5, log_every=10, retrieval_repeats=2),
        text_encoder="hash:64")


@pytest.fixture(scope="module")
def data_root(tmp_path_factory):
    """Both datasets, with 32 test motions (zero features: the end-to-end run checks the plumbing)."""
    root = tmp_path_factory.mktemp("evaluator-data")
    write_synthetic_dataset(root / "loco3dfront", SyntheticConfig(pairs_per_split=(24, 2, 30), shards_per_split=1))
    write_synthetic_interactions(root / "sampaug", SyntheticConfig(pairs_per_split=(6, 2, 2)))
    return root


def test_info_nce_masks_negatives_with_near_duplicate_captions():
    motion = torch.nn.functional.normalize(torch.randn(2, 4), dim=-1)
    same = torch.ones(2, 3)
    # with the only negative masked, each row is a softmax over its positive alone
    assert filtered_info_nce(motion, motion.flip(0), same, 0.1, 0.8).item() == pytest.approx(0.0, abs=1e-6)
    equal = torch.ones(2, 4) / 2.0
    unfiltered = filtered_info_nce(equal, equal, same, 0.1, threshold=1.5)
    assert unfiltered.item() == pytest.approx(np.log(2.0), rel=1e-5)


def test_pooled_stats_are_those_of_the_union():
    rng = np.random.default_rng(0)
    a, b = rng.normal(1.0, 2.0, (30, 3)), rng.normal(-1.0, 0.5, (70, 3))
    parts = [NormStats(len(x), x.mean(0), x.std(0)) for x in (a, b)]
    mean, std = pooled_stats(parts)
    union = np.concatenate([a, b])
    np.testing.assert_allclose(mean, union.mean(0), atol=1e-12)
    np.testing.assert_allclose(std, union.std(0), atol=1e-12)


def test_training_learns_a_pairing(tmp_path):
    rng = np.random.default_rng(1)
    patterns = rng.normal(size=(64, 263)).astype(np.float32)
    features = [p + 0.1 * rng.normal(size=(int(rng.integers(20, 60)), 263)).astype(np.float32) for p in patterns]
    words = ["".join(chr(97 + int(c)) for c in f"{i:03d}") for i in range(128)]  # the hash encoder reads letters
    motions = CaptionedMotions([f"m{i}" for i in range(64)], [[f"{words[i]} {words[64 + i]}", words[i]] for i in range(64)],
                               features)
    text = CachedTextEncoder(HashingTextEncoder(64))
    stats = (torch.zeros(263), torch.ones(263))
    before = EvaluatorTrainer(_tiny(0), motions, stats, tmp_path / "untrained", text).run(progress=False)
    after = EvaluatorTrainer(_tiny(60), motions, stats, tmp_path / "trained", text).run(progress=False)
    chance = text_to_motion_retrieval(before, motions, repeats=4, seed=0)["R@1"]
    learned = text_to_motion_retrieval(after, motions, repeats=4, seed=0)["R@1"]
    assert chance < 0.2 and learned > 0.6, (chance, learned)


def test_a_run_folder_is_reproducible_and_loads_back(data_root, tmp_path):
    text = CachedTextEncoder(HashingTextEncoder(64))
    metrics = train_evaluator(_tiny(3), data_root, tmp_path / "a", text, progress=False)
    assert metrics["test_motions"] == 32 and metrics["train_motions"] == 30
    assert 0.0 <= metrics["text_to_motion"]["R@1"] <= metrics["text_to_motion"]["R@3"] <= 1.0
    assert metrics["text_to_motion"]["batches"] == 2
    for name in ("last.pt", "config.json", "loss.csv", "metrics.json"):
        assert (tmp_path / "a" / name).is_file(), name
    assert EvaluatorConfig.from_dict(json.loads((tmp_path / "a" / "config.json").read_text())).text_dim == 64
    train_evaluator(_tiny(3), data_root, tmp_path / "b", text, progress=False)
    test = read_captioned_motions(data_root, "test")
    pairs = [(f, t[0]) for f, t in zip(test.features, test.texts)]
    first, second = load_evaluator(tmp_path / "a", text), load_evaluator(tmp_path / "b", text)
    np.testing.assert_array_equal(first.embed(pairs)[0], second.embed(pairs)[0])
    rows = [{"features": f.ravel(), "num_frames": len(f), "text": t} for f, t in pairs]
    scored = score_samples(first, rows, test.features, repeats=2)
    assert scored["fid"] == pytest.approx(0.0, abs=1e-6) and scored["num_samples"] == 32


def test_a_test_split_smaller_than_a_retrieval_batch_is_refused(body_root, tmp_path):
    with pytest.raises(DatasetError, match="test split has 8 motions"):
        train_evaluator(_tiny(1), body_root, tmp_path / "run", CachedTextEncoder(HashingTextEncoder(64)), progress=False)
