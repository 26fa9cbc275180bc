"""Text-to-motion metrics on evaluator embeddings (Guo et al. 2022's definitions).

- FID: Fréchet distance between Gaussians fitted to two sets of motion embeddings.
- R-precision top-k: the test set is shuffled into batches of 32 (the remainder is dropped);
  each motion ranks the batch's 32 texts by Euclidean distance and counts as a hit when its own
  text is among the k nearest (a tie counts as a hit: exact duplicates, such as one motion
  placed in several rooms with one caption, do not push each other out). The mean over
  `repeats` shuffles; chance is k/32.
- Text-to-motion retrieval R@k (the evaluator's own accuracy): the same with texts as queries and
  motions as candidates.
- Diversity: the mean distance between the embeddings of `min(300, N)` random pairs (two
  independent draws without replacement, as Guo et al.'s 300 of a test set of thousands).
- Multimodality: per text, the mean distance of `min(10, R)` random pairs of its R generated
  motions (Guo et al.: 100 texts x 30 motions x 10 pairs), averaged over the texts.
- Matching score: the mean distance between each motion and its own text.

Every function takes a `seed` and draws from its own generator: same inputs, same numbers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np
from scipy import linalg

from motion.features import FEATURE_DIM

RETRIEVAL_BATCH = 32
DIVERSITY_PAIRS = 300
MULTIMODALITY_PAIRS = 10


def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """FID between embedding sets (Na, D) and (Nb, D): |mu_a - mu_b|^2 + Tr(Ca + Cb - 2 sqrt(Ca Cb))."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or min(len(a), len(b)) < 2:
        raise ValueError(f"FID needs two sets of >= 2 embeddings of one size, got {a.shape} and {b.shape}")
    mu_a, mu_b = a.mean(0), b.mean(0)
    cov_a, cov_b = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    root = linalg.sqrtm(cov_a @ cov_b)
    if not np.isfinite(root).all():  # singular product: regularise as Guo et al.'s (pytorch-fid) code
        offset = np.eye(len(cov_a)) * 1e-6
        root = linalg.sqrtm((cov_a + offset) @ (cov_b + offset))
    value = np.sum((mu_a - mu_b) ** 2) + np.trace(cov_a) + np.trace(cov_b) - 2.0 * np.trace(np.real(root))
    return float(max(value, 0.0))


def _batches(count: int, rng: np.random.Generator, batch: int) -> np.ndarray:
    if count < batch:
        raise ValueError(f"retrieval in batches of {batch} needs >= {batch} pairs, got {count}")
    order = rng.permutation(count)
    return order[: count - count % batch].reshape(-1, batch)


def batch_retrieval(queries: np.ndarray, candidates: np.ndarray, ks: Sequence[int] = (1, 2, 3),
                    batch: int = RETRIEVAL_BATCH, repeats: int = 1, seed: int = 0) -> dict[int, float]:
    """Top-k accuracy of finding candidate i for query i among the `batch` candidates of its
    batch (Euclidean distance), averaged over `repeats` seeded shuffles: {k: accuracy}."""
    queries, candidates = np.asarray(queries, np.float64), np.asarray(candidates, np.float64)
    if queries.shape != candidates.shape:
        raise ValueError(f"queries {queries.shape} and candidates {candidates.shape} must pair up")
    rng = np.random.default_rng(seed)
    hits = {k: [] for k in ks}
    for _ in range(repeats):
        for rows in _batches(len(queries), rng, batch):
            distance = np.linalg.norm(queries[rows, None] - candidates[None, rows], axis=-1)
            # rank of the true candidate: how many are strictly nearer (ties count for the query)
            rank = (distance < np.diag(distance)[:, None]).sum(1)
            for k in ks:
                hits[k].append(rank < k)
    return {k: float(np.concatenate(v).mean()) for k, v in hits.items()}


def r_precision(motions: np.ndarray, texts: np.ndarray, ks: Sequence[int] = (1, 2, 3),
                repeats: int = 1, seed: int = 0) -> dict[int, float]:
    """Guo et al.'s R-precision: motions query their own text among 32 (`batch_retrieval`)."""
    return batch_retrieval(motions, texts, ks, repeats=repeats, seed=seed)


def diversity(embeddings: np.ndarray, pairs: int = DIVERSITY_PAIRS, seed: int = 0) -> float:
    """Mean distance of `min(pairs, N)` random pairs (two draws without replacement)."""
    embeddings = np.asarray(embeddings, np.float64)
    count = min(pairs, len(embeddings))
    if count < 2:
        raise ValueError(f"diversity needs >= 2 embeddings, got {len(embeddings)}")
    rng = np.random.default_rng(seed)
    first, second = rng.choice(len(embeddings), count, replace=False), rng.choice(len(embeddings), count, replace=False)
    return float(np.linalg.norm(embeddings[first] - embeddings[second], axis=-1).mean())


def multimodality(groups: np.ndarray, pairs: int = MULTIMODALITY_PAIRS, seed: int = 0) -> float:
    """(T, R, D) embeddings of R motions generated for each of T texts -> the mean over texts of
    the mean distance of `min(pairs, R)` random pairs among a text's motions."""
    groups = np.asarray(groups, np.float64)
    if groups.ndim != 3 or groups.shape[1] < 2:
        raise ValueError(f"multimodality needs (texts, >= 2 motions per text, dim), got {groups.shape}")
    count = min(pairs, groups.shape[1])
    rng = np.random.default_rng(seed)
    first = np.stack([rng.choice(groups.shape[1], count, replace=False) for _ in groups])
    second = np.stack([rng.choice(groups.shape[1], count, replace=False) for _ in groups])
    index = np.arange(len(groups))[:, None]
    return float(np.linalg.norm(groups[index, first] - groups[index, second], axis=-1).mean())


def matching_score(motions: np.ndarray, texts: np.ndarray) -> float:
    """Mean Euclidean distance between each motion and its own text embedding."""
    return float(np.linalg.norm(np.asarray(motions, np.float64) - np.asarray(texts, np.float64), axis=-1).mean())


def motion_text_metrics(motions: np.ndarray, texts: np.ndarray, reference: np.ndarray, repeats: int = 20,
                        seed: int = 0) -> dict[str, float | int]:
    """FID against `reference` (embeddings of the ground truth), R-precision top-1/2/3, matching
    score and diversity of paired (motion, text) embeddings, with the counts behind them."""
    precision = r_precision(motions, texts, repeats=repeats, seed=seed)
    return {
        "fid": frechet_distance(motions, reference),
        **{f"r_precision_top{k}": v for k, v in precision.items()},
        "matching_score": matching_score(motions, texts),
        "diversity": diversity(motions, seed=seed),
        "num_samples": int(len(motions)),
        "num_reference": int(len(reference)),
        "r_precision_batches": int(len(motions) // RETRIEVAL_BATCH) * repeats,
        "diversity_pairs": int(min(DIVERSITY_PAIRS, len(motions))),
    }


class Embedder(Protocol):
    """What the metrics need of an evaluator (`model.evaluator.net.TextMotionEvaluator`)."""

    def embed_motions(self, features: Sequence[np.ndarray]) -> np.ndarray: ...

    def embed(self, pairs: Sequence[tuple[np.ndarray, str]]) -> tuple[np.ndarray, np.ndarray]: ...


def row_features(row: Mapping) -> np.ndarray:
    """A samples or dataset row's `features` as (num_frames, 263)."""
    return np.asarray(row["features"], np.float32).reshape(int(row["num_frames"]), FEATURE_DIM)


def score_samples(evaluator: Embedder, samples: Sequence[Mapping], reference: Sequence[np.ndarray],
                  repeats: int = 20, seed: int = 0) -> dict[str, float | int]:
    """`motion_text_metrics` of samples-table rows (`features`, `num_frames`, `text`, as `lift`
    and `interact` write them) against ground-truth features (N_i, 263)."""
    motions, texts = evaluator.embed([(row_features(row), row["text"]) for row in samples])
    return motion_text_metrics(motions, texts, evaluator.embed_motions(list(reference)), repeats, seed)
