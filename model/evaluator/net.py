"""The text-motion evaluator (the role of Guo et al.'s T2M evaluator): a contrastive motion
encoder and text head in one embedding space, TMR-style.

The motion encoder is a small transformer over the 263-d HumanML3D features (normalised with the
training datasets' feature statistics), cut into windows of `unit_length` frames (Guo et al.'s
movement encoder also downsamples by 4; it keeps the transformer cheap on CPU), read out through
a learned summary token; the text side is
the frozen sentence embedding (`model.core.text`, MiniLM by default) through a small MLP. Both outputs
are L2-normalised. `load_evaluator` rebuilds a trained one from its run folder
(`model.evaluator.train` writes it); its `embed` is what the metrics (`model.evaluator.metrics`)
read.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from model.core.checkpoint import load_checkpoint
from model.core.data import pad_frames
from model.core.text import TextEncoder, build_text_encoder
from motion.features import FEATURE_DIM

CHECKPOINT = "last.pt"
CONFIG = "config.json"
METRICS = "metrics.json"
TEXT_CACHE = "text_embeddings.pt"


@dataclass
class EvaluatorNetConfig:
    """Sizes of the two encoders.

    Args:
        latent_dim: size of the shared embedding (small, so that FID's covariances are estimable
            from a few hundred motions).
        model_dim: width of the motion transformer.
        num_layers: its encoder layers.
        num_heads: its attention heads.
        ff_dim: its feed-forward width.
        dropout: its dropout rate (training only).
        text_hidden: hidden width of the text head's MLP.
        unit_length: frames per input token (a strided convolution over the features).
        max_frames: longest motion (learned positional embedding length).
    """

    latent_dim: int = 64
    model_dim: int = 128
    num_layers: int = 2
    num_heads: int = 4
    ff_dim: int = 256
    dropout: float = 0.1
    text_hidden: int = 256
    unit_length: int = 4
    max_frames: int = 196


@dataclass
class EvaluatorTrainConfig:
    """Contrastive training (InfoNCE over a batch; `learning_rate` of `model.stages.train` reads the
    schedule fields).

    Args:
        steps: optimisation steps.
        batch_size: motions per batch (the InfoNCE negatives).
        lr: AdamW's (peak) learning rate.
        weight_decay: AdamW's weight decay.
        lr_schedule: "constant" or "cosine" (linear warm-up over warmup_steps, then cosine to 0).
        warmup_steps: warm-up steps of the cosine schedule.
        temperature: InfoNCE temperature (TMR: 0.1).
        filter_threshold: negatives whose caption embedding has a cosine similarity above this
            with the positive's caption are masked out of the loss (TMR: 0.8).
        ema_decay: EMA of the weights kept for evaluation.
        grad_clip: max gradient norm (0 disables).
        bucket_batches: sort each window of this many batches by motion length so that batches
            pad less (`model.core.data.StepBatchSampler`; 0 = plain shuffling).
        log_every: steps between loss rows.
        retrieval_repeats: shuffles of the test split into batches of 32 whose R@k are averaged.
        seed: global seed (initialisation, data order, captions, dropout).
    """

    steps: int = 2000
    batch_size: int = 32
    lr: float = 3e-4
    weight_decay: float = 1e-4
    lr_schedule: str = "cosine"
    warmup_steps: int = 100
    temperature: float = 0.1
    filter_threshold: float = 0.8
    ema_decay: float = 0.999
    grad_clip: float = 1.0
    bucket_batches: int = 8
    log_every: int = 100
    retrieval_repeats: int = 20
    seed: int = 0


@dataclass
class EvaluatorConfig:
    """Everything that rebuilds and retrains an evaluator; saved beside its weights.

    Args:
        text_encoder: frozen sentence encoder spec of `model.core.text.build_text_encoder`.
        text_dim: its embedding size (set from the encoder at training).
    """

    net: EvaluatorNetConfig = field(default_factory=EvaluatorNetConfig)
    train: EvaluatorTrainConfig = field(default_factory=EvaluatorTrainConfig)
    text_encoder: str = "minilm"
    text_dim: int = 384

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EvaluatorConfig:
        """Inverse of `to_dict`; unknown keys raise TypeError."""
        rest = {k: v for k, v in data.items() if k not in ("net", "train")}
        return cls(net=EvaluatorNetConfig(**data.get("net", {})),
                   train=EvaluatorTrainConfig(**data.get("train", {})), **rest)


class MotionEncoder(nn.Module):
    """(B, N, 263) normalised features + (B, N) valid mask -> (B, latent) unit vectors."""

    def __init__(self, cfg: EvaluatorNetConfig) -> None:
        super().__init__()
        self.unit = cfg.unit_length
        self.input = nn.Conv1d(FEATURE_DIM, cfg.model_dim, cfg.unit_length, stride=cfg.unit_length)
        self.summary = nn.Parameter(torch.randn(1, 1, cfg.model_dim) * 0.02)
        self.position = nn.Parameter(torch.randn(1, math.ceil(cfg.max_frames / self.unit) + 1, cfg.model_dim) * 0.02)
        layer = nn.TransformerEncoderLayer(cfg.model_dim, cfg.num_heads, cfg.ff_dim, cfg.dropout,
                                           activation="gelu", batch_first=True, norm_first=True)
        self.encoder = nn.TransformerEncoder(layer, cfg.num_layers, enable_nested_tensor=False)
        self.output = nn.Sequential(nn.LayerNorm(cfg.model_dim), nn.Linear(cfg.model_dim, cfg.latent_dim))
        self.max_frames = cfg.max_frames

    def forward(self, features: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        frames = features.shape[1]
        if frames > self.max_frames:
            raise ValueError(f"motions of {frames} frames, the evaluator reads at most {self.max_frames}")
        pad = -frames % self.unit
        units = self.input(F.pad(features, (0, 0, 0, pad)).transpose(1, 2)).transpose(1, 2)
        # a token is valid when its window holds a valid frame (padded frames are zeros)
        unit_valid = F.pad(valid, (0, pad)).reshape(len(valid), -1, self.unit).any(-1)
        tokens = torch.cat([self.summary.expand(len(features), -1, -1), units], dim=1)
        tokens = tokens + self.position[:, : tokens.shape[1]]
        padding = torch.cat([torch.zeros_like(valid[:, :1]), ~unit_valid], dim=1)
        hidden = self.encoder(tokens, src_key_padding_mask=padding)
        return F.normalize(self.output(hidden[:, 0]), dim=-1)


class TextHead(nn.Module):
    """(B, text_dim) frozen sentence embeddings -> (B, latent) unit vectors."""

    def __init__(self, cfg: EvaluatorNetConfig, text_dim: int) -> None:
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(text_dim, cfg.text_hidden), nn.GELU(), nn.Dropout(cfg.dropout),
                                 nn.Linear(cfg.text_hidden, cfg.latent_dim))

    def forward(self, sentence: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.mlp(sentence), dim=-1)


class EvaluatorNet(nn.Module):
    """Both encoders, and the feature normalisation as buffers (saved with the weights)."""

    def __init__(self, cfg: EvaluatorConfig, mean: torch.Tensor, std: torch.Tensor) -> None:
        super().__init__()
        self.motion = MotionEncoder(cfg.net)
        self.text = TextHead(cfg.net, cfg.text_dim)
        self.register_buffer("mean", mean.float().clone())
        self.register_buffer("std", std.float().clone())

    def encode_motion(self, features: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """Raw (unnormalised) padded features (B, N, 263) -> (B, latent)."""
        return self.motion((features - self.mean) / self.std * valid[..., None], valid)

    def encode_text(self, sentence: torch.Tensor) -> torch.Tensor:
        return self.text(sentence)


def padded_batch(features: Sequence[np.ndarray | torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """Variable-length (N_i, 263) motions -> padded (B, N, 263) float32 and the (B, N) valid mask."""
    sequences = []
    for i, f in enumerate(features):
        tensor = torch.as_tensor(np.asarray(f, dtype=np.float32))
        if tensor.ndim != 2 or tensor.shape[1] != FEATURE_DIM or len(tensor) < 1:
            raise ValueError(f"motion {i}: features of shape {tuple(tensor.shape)}, expected (N>=1, {FEATURE_DIM})")
        sequences.append(tensor)
    frames = pad_frames(sequences)
    return frames["padded"], frames["valid"]


class TextMotionEvaluator:
    """A trained evaluator: the networks (EMA weights, eval mode) and the sentence encoder.

    Args:
        net: the networks.
        config: their config.
        text: the frozen sentence encoder of `config.text_encoder`.
        batch_size: motions per forward pass in `embed_motions`.
    """

    def __init__(self, net: EvaluatorNet, config: EvaluatorConfig, text: TextEncoder, batch_size: int = 64) -> None:
        self.net, self.config, self.text, self.batch_size = net.eval(), config, text, batch_size

    @torch.no_grad()
    def embed_motions(self, features: Sequence[np.ndarray | torch.Tensor]) -> np.ndarray:
        """(len(features), latent) embeddings of raw (N_i, 263) HumanML3D feature arrays."""
        out = []
        for start in range(0, len(features), self.batch_size):
            padded, valid = padded_batch(features[start: start + self.batch_size])
            out.append(self.net.encode_motion(padded, valid))
        return torch.cat(out).numpy() if out else np.zeros((0, self.config.net.latent_dim), np.float32)

    @torch.no_grad()
    def embed_texts(self, texts: Sequence[str]) -> np.ndarray:
        """(len(texts), latent) embeddings of captions."""
        if not texts:
            return np.zeros((0, self.config.net.latent_dim), np.float32)
        return self.net.encode_text(self.text.encode(list(texts))).numpy()

    def embed(self, pairs: Sequence[tuple[np.ndarray, str]]) -> tuple[np.ndarray, np.ndarray]:
        """(motion embeddings, text embeddings), each (len(pairs), latent), of (features, text) pairs."""
        return self.embed_motions([f for f, _ in pairs]), self.embed_texts([t for _, t in pairs])


def _config(path: Path, data: dict[str, Any]) -> EvaluatorConfig:
    try:
        return EvaluatorConfig.from_dict(data["config"])
    except (TypeError, ValueError) as error:
        raise ValueError(f"{path}: its config is not an evaluator config ({error})") from None


def evaluator_config(path: Path) -> EvaluatorConfig:
    """The config of the evaluator checkpoint `path`; ValueError naming the file when it is none."""
    return _config(path, load_checkpoint(path, "evaluator"))


def load_evaluator(folder: Path, text_encoder: TextEncoder | None = None) -> TextMotionEvaluator:
    """The evaluator trained into `folder` (e.g. RUNS/evaluator); `text_encoder` overrides the
    config's (tests pass a hashing encoder). ValueError naming the file when it is none."""
    path = Path(folder) / CHECKPOINT
    data = load_checkpoint(path, "evaluator")
    cfg = _config(path, data)
    text = text_encoder or build_text_encoder(cfg.text_encoder, Path(folder) / TEXT_CACHE)
    if text.dim != cfg.text_dim:
        raise ValueError(f"{path}: trained on {cfg.text_dim}-d sentence embeddings, the encoder gives {text.dim}")
    net = EvaluatorNet(cfg, data["ema"]["mean"], data["ema"]["std"])
    net.load_state_dict(data["ema"])
    return TextMotionEvaluator(net, cfg, text)
