"""Training of the text-motion evaluator (`model.evaluator.net`) on both datasets' train splits.

The motions are those the body stages read (`model.body.data.load_motions`: Loco-3D-FRONT one
row per source motion, and the SAMP augmentation's segments), of which the evaluator keeps the
263 HumanML3D features. Loss: symmetric InfoNCE between the batch's motion and caption
embeddings, where a negative whose caption's sentence embedding has a cosine above
`filter_threshold` with the positive's caption is masked (TMR's filtering: near-duplicate
captions are no negatives). The caption of a motion is drawn per epoch (`model.core.data.item_caption`),
the batch order is `model.core.data.StepBatchSampler`'s, and all randomness is seeded from
(seed, step), so a run is reproducible.

The run folder gets `last.pt` (weights, EMA weights, config; `model.core.checkpoint` format),
`config.json`, `loss.csv`, `text_embeddings.pt` (the sentence embedding cache) and
`metrics.json` (text-to-motion R@1/R@3 on the test split against 31 distractors).
"""

from __future__ import annotations

import csv
import logging
import os
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torch.optim.swa_utils import AveragedModel
from tqdm import tqdm

from contract.atomic import atomic_write_json
from contract.dataset import open_dataset
from contract.errors import DatasetError
from contract.manifest import NormStats
from contract.tables import LOCO3DFRONT, SAMPAUG
from model.body.data import MIN_STD, load_motions
from model.core.checkpoint import save_checkpoint
from model.core.data import StepBatchSampler, item_caption
from model.core.optim import ema_update, learning_rate
from model.core.seeds import step_seed
from model.core.text import CachedTextEncoder, TextEncoder, build_text_encoder
from model.evaluator.metrics import RETRIEVAL_BATCH, batch_retrieval
from model.evaluator.net import (
    CHECKPOINT,
    CONFIG,
    METRICS,
    TEXT_CACHE,
    EvaluatorConfig,
    EvaluatorNet,
    TextMotionEvaluator,
    padded_batch,
)
from motion.features import FEATURE_DIM

log = logging.getLogger(__name__)


@dataclass
class CaptionedMotions:
    """Motions (raw (N_i, 263) features) with their captions and ids."""

    sample_ids: list[str]
    texts: list[list[str]]
    features: list[np.ndarray]

    def __len__(self) -> int:
        return len(self.sample_ids)

    @property
    def lengths(self) -> np.ndarray:
        return np.array([len(f) for f in self.features], dtype=np.int64)


def dataset_folders(data: Path) -> tuple[Path | None, Path | None]:
    """DATA/loco3dfront and DATA/sampaug where they hold a manifest (either may be absent)."""
    folders = [Path(data) / name for name in (LOCO3DFRONT, SAMPAUG)]
    loco, samp = (f if (f / "manifest.json").is_file() else None for f in folders)
    if loco is None and samp is None:
        raise DatasetError(f"{data}: neither {LOCO3DFRONT}/ nor {SAMPAUG}/ holds a manifest.json")
    return loco, samp


def read_captioned_motions(data: Path, split: str, max_frames: int = 196) -> CaptionedMotions:
    """The split's motions of the data root's datasets, as the body stages read them."""
    skipped: Counter = Counter()
    motions = load_motions(*dataset_folders(data), split, max_frames, skipped)
    if skipped:
        log.warning("split %r: skipped %d motions: %s", split, sum(skipped.values()), dict(skipped))
    vectors = motions.vectors[:, -FEATURE_DIM:]
    features = [vectors[a:b] for a, b in zip(motions.offsets[:-1], motions.offsets[1:])]
    return CaptionedMotions(motions.sample_ids, motions.texts, features)


def pooled_stats(parts: list[NormStats]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and population std of the union of the sets that `parts` describe."""
    counts = np.array([p.count for p in parts], np.float64)[:, None]
    mean = (counts * np.stack([p.mean for p in parts])).sum(0) / counts.sum()
    second = (counts * np.stack([p.std ** 2 + p.mean ** 2 for p in parts])).sum(0) / counts.sum()
    return mean, np.sqrt(np.maximum(second - mean ** 2, 0.0))


def feature_stats(data: Path) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean and std (263,) of the features over the train splits of the data root's datasets:
    the manifests' `features` statistics pooled by count; stds floored at `MIN_STD` (procedural
    data has constant channels, which `BuiltDataset.norm_stats` refuses)."""
    mean, std = pooled_stats([open_dataset(f).manifest.stats["features"] for f in dataset_folders(data) if f])
    return torch.from_numpy(mean.astype(np.float32)), torch.from_numpy(np.maximum(std, MIN_STD).astype(np.float32))


def filtered_info_nce(motion: torch.Tensor, text: torch.Tensor, sentence: torch.Tensor, temperature: float,
                      threshold: float) -> torch.Tensor:
    """Symmetric InfoNCE of paired unit embeddings (B, D); pairs i != j whose sentence
    embeddings (B, S) have a cosine above `threshold` are masked out as negatives."""
    logits = text @ motion.T / temperature
    unit = F.normalize(sentence, dim=-1)
    duplicate = (unit @ unit.T > threshold) & ~torch.eye(len(logits), dtype=torch.bool, device=logits.device)
    logits = logits.masked_fill(duplicate, float("-inf"))
    target = torch.arange(len(logits), device=logits.device)
    return 0.5 * (F.cross_entropy(logits, target) + F.cross_entropy(logits.T, target))


def text_to_motion_retrieval(evaluator: TextMotionEvaluator, motions: CaptionedMotions, repeats: int,
                             seed: int) -> dict[str, float | int]:
    """R@1 / R@3 of each motion's first caption retrieving it among 31 other motions (batches of
    32 of a seeded shuffle, averaged over `repeats` shuffles)."""
    texts = [t[0] for t in motions.texts]
    motion_emb, text_emb = evaluator.embed(list(zip(motions.features, texts)))
    recall = batch_retrieval(text_emb, motion_emb, (1, 3), repeats=repeats, seed=seed)
    batch = RETRIEVAL_BATCH
    return {"R@1": recall[1], "R@3": recall[3], "chance_R@1": 1 / batch, "chance_R@3": 3 / batch,
            "batch_size": batch, "batches": (len(motions) // batch) * repeats, "motions": len(motions),
            "query": "each motion's first caption"}


class EvaluatorTrainer:
    """One training run of an evaluator on `train`, writing into `out`.

    Args:
        cfg: the config (its `text_dim` is set from the encoder).
        train: the training motions.
        stats: (mean, std) (263,) feature normalisation.
        out: the run folder.
        text_encoder: overrides `cfg.text_encoder` (tests pass a hashing encoder).
    """

    def __init__(self, cfg: EvaluatorConfig, train: CaptionedMotions, stats: tuple[torch.Tensor, torch.Tensor],
                 out: Path, text_encoder: TextEncoder | None = None) -> None:
        self.out = Path(out)
        self.text = text_encoder or build_text_encoder(cfg.text_encoder, self.out / TEXT_CACHE)
        cfg.text_dim = self.text.dim
        self.cfg, self.train_set = cfg, train
        captions = sorted({c for texts in train.texts for c in texts})
        self.sentences = dict(zip(captions, self.text.encode(captions)))  # every caption encoded once
        torch.manual_seed(cfg.train.seed)
        self.net = EvaluatorNet(cfg, *stats)
        self.ema = AveragedModel(self.net, avg_fn=ema_update(cfg.train.ema_decay), use_buffers=True)
        self.optimizer = torch.optim.AdamW(self.net.parameters(), lr=cfg.train.lr, weight_decay=cfg.train.weight_decay)
        self.sampler = StepBatchSampler(len(train), min(cfg.train.batch_size, len(train)), cfg.train.seed,
                                        lengths=train.lengths, bucket_batches=cfg.train.bucket_batches)

    def _loss(self, step: int) -> torch.Tensor:
        tc = self.cfg.train
        torch.manual_seed(step_seed(tc.seed, 0, step))  # dropout
        keys = self.sampler.batch(step)
        items = [item_caption(key, self.train_set.sample_ids, self.train_set.texts, tc.seed) for key in keys]
        padded, valid = padded_batch([self.train_set.features[i] for i, _ in items])
        sentence = torch.stack([self.sentences[text] for _, text in items])
        return filtered_info_nce(self.net.encode_motion(padded, valid), self.net.encode_text(sentence), sentence,
                                 tc.temperature, tc.filter_threshold)

    def run(self, progress: bool = True) -> TextMotionEvaluator:
        """Train `cfg.train.steps` steps, write the run folder but `metrics.json`; returns the
        EMA evaluator."""
        tc = self.cfg.train
        self.out.mkdir(parents=True, exist_ok=True)
        atomic_write_json(self.out / CONFIG, self.cfg.to_dict(), indent=2)
        rows, window = [], []
        self.net.train()
        for step in tqdm(range(tc.steps), desc="evaluator", unit="step", disable=not progress, mininterval=2.0):
            loss = self._loss(step)
            for group in self.optimizer.param_groups:
                group["lr"] = learning_rate(tc, step)
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if tc.grad_clip > 0:
                nn.utils.clip_grad_norm_(self.net.parameters(), tc.grad_clip)
            self.optimizer.step()
            self.ema.update_parameters(self.net)
            window.append(loss.item())
            if (step + 1) % tc.log_every == 0 or step + 1 == tc.steps:
                rows.append({"step": step + 1, "info_nce": f"{np.mean(window):.6f}"})
                window = []
        with (self.out / "loss.csv").open("w", newline="") as f:
            writer = csv.DictWriter(f, ["step", "info_nce"])
            writer.writeheader()
            writer.writerows(rows)
        save_checkpoint(self.out / CHECKPOINT, {
            "kind": "evaluator", "config": self.cfg.to_dict(), "step": tc.steps, "model": self.net.state_dict(),
            "ema": self.ema.module.state_dict(), "ema_count": int(self.ema.n_averaged)})
        if isinstance(self.text, CachedTextEncoder):
            self.text.save()
        return TextMotionEvaluator(self.ema.module, self.cfg, self.text)


def train_evaluator(cfg: EvaluatorConfig, data: Path, out: Path, text_encoder: TextEncoder | None = None,
                    progress: bool = True) -> dict:
    """Train on the train splits of the data root's datasets and score text-to-motion retrieval
    on its test split; writes `out` (see the module docstring) and returns the metrics."""
    tic = time.perf_counter()
    load_before = os.getloadavg()
    train = read_captioned_motions(data, "train", cfg.net.max_frames)
    test = read_captioned_motions(data, "test", cfg.net.max_frames)
    if len(test) < RETRIEVAL_BATCH:
        raise DatasetError(f"{data}: the test split has {len(test)} motions, retrieval against 31 distractors "
                           f"needs >= {RETRIEVAL_BATCH}")
    evaluator = EvaluatorTrainer(cfg, train, feature_stats(data), out, text_encoder).run(progress)
    metrics = {
        "text_to_motion": text_to_motion_retrieval(evaluator, test, cfg.train.retrieval_repeats, cfg.train.seed),
        "train_motions": len(train), "test_motions": len(test), "steps": cfg.train.steps,
        "wall_seconds": round(time.perf_counter() - tic, 1), "torch_threads": torch.get_num_threads(),
        "load_average_1min": {"start": round(load_before[0], 2), "end": round(os.getloadavg()[0], 2)},
    }
    atomic_write_json(Path(out) / METRICS, metrics, indent=2)
    return metrics
