"""Text-to-motion metrics on hand-built embeddings."""

import numpy as np
import pytest

from model.evaluator.metrics import (
    batch_retrieval,
    diversity,
    frechet_distance,
    matching_score,
    motion_text_metrics,
    multimodality,
    r_precision,
)


def _gaussian(count: int, dim: int = 8, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(count, dim))


def test_fid_of_identical_sets_is_zero_and_of_a_shift_its_squared_length():
    a = _gaussian(500)
    assert frechet_distance(a, a) == pytest.approx(0.0, abs=1e-8)
    shift = np.arange(8) * 0.1
    assert frechet_distance(a, a + shift) == pytest.approx(float(shift @ shift), rel=1e-6)
    assert frechet_distance(a, a * 2.0) > 1.0


def test_fid_refuses_sets_of_different_sizes():
    with pytest.raises(ValueError, match="two sets"):
        frechet_distance(_gaussian(10, 4), _gaussian(10, 5))


def test_r_precision_of_matched_pairs_is_one_and_of_a_shuffled_pairing_chance():
    motions = _gaussian(3200)
    texts = motions + 0.01 * _gaussian(3200, seed=1)
    assert r_precision(motions, texts) == {1: 1.0, 2: 1.0, 3: 1.0}
    shuffled = texts[np.random.default_rng(2).permutation(len(texts))]
    precision = r_precision(motions, shuffled, repeats=5)
    # 16000 queries: the standard error of a rate near 3/32 is 0.0023
    for k in (1, 2, 3):
        assert precision[k] == pytest.approx(k / 32, abs=0.012)


def test_batch_retrieval_is_seeded_and_needs_a_full_batch():
    queries, candidates = _gaussian(100), _gaussian(100, seed=3)
    assert batch_retrieval(queries, candidates, seed=4) == batch_retrieval(queries, candidates, seed=4)
    with pytest.raises(ValueError, match="batches of 32"):
        batch_retrieval(queries[:31], candidates[:31])


def test_diversity_of_identical_motions_is_zero_and_scales_with_the_spread():
    assert diversity(np.ones((50, 8))) == 0.0
    points = _gaussian(400)
    assert diversity(points * 3.0, seed=5) == pytest.approx(3.0 * diversity(points, seed=5))
    # two points at distance 2, half of the draws on each: E = 2 * P(different) = 1
    two = np.repeat([[1.0, 0.0], [-1.0, 0.0]], 150, axis=0)
    assert diversity(two, seed=6) == pytest.approx(1.0, abs=0.2)


def test_multimodality_is_zero_for_repeated_samples_however_the_texts_differ():
    groups = np.repeat(_gaussian(6)[:, None], 5, axis=1)
    assert multimodality(groups) == 0.0
    spread = groups + _gaussian(30).reshape(6, 5, 8)
    assert multimodality(spread * 2.0, seed=7) == pytest.approx(2.0 * multimodality(spread, seed=7))
    with pytest.raises(ValueError, match=">= 2 motions"):
        multimodality(groups[:, :1])


def test_motion_text_metrics_reports_the_counts_behind_them():
    motions = _gaussian(70)
    metrics = motion_text_metrics(motions, motions, motions, repeats=3)
    assert metrics["fid"] == pytest.approx(0.0, abs=1e-8) and metrics["matching_score"] == 0.0
    assert metrics["r_precision_top1"] == 1.0
    assert metrics["num_samples"] == 70 and metrics["r_precision_batches"] == 6 and metrics["diversity_pairs"] == 70
    assert matching_score(motions, motions + 1.0) == pytest.approx(np.sqrt(8))
