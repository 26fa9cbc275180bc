"""MDM-style transformer denoiser over frames of `[x~_t ; m]`, reused by every motion model.

Condition dict keys: `text` (B, text_dim) embeddings, `known` (B, N, D) clean values and
`known_mask` (B, N, D) in {0, 1} imposed on the input (x~_t = m * known + (1 - m) * x_t),
`valid` (B, N) bool (False on padding), optional `text_dropped` (B,) bool (null text).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from model.config import DenoiserConfig
from model.diffusion import TEXT_DROPPED

PREFIX_TOKENS = 2  # timestep, text


def sinusoidal_encoding(position: torch.Tensor, dim: int) -> torch.Tensor:
    """(..., dim) sine/cosine encoding of "Attention is all you need" at (...) positions."""
    freq = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32, device=position.device)
                     * (-math.log(10000.0) / dim))
    angle = position.to(torch.float32)[..., None] * freq
    return torch.stack([torch.sin(angle), torch.cos(angle)], dim=-1).flatten(-2)


def impose(xt: torch.Tensor, cond: dict) -> torch.Tensor:
    """x~_t = m * known + (1 - m) * x_t."""
    mask = cond["known_mask"]
    return mask * cond["known"] + (1 - mask) * xt


class MotionEmbedding(nn.Module):
    """Tokens `[timestep, text, frames...]` with positional encoding, and the padding mask.

    Args:
        cfg: sizes.
        extra_frame_dim: channels of per-frame features concatenated to `[x~_t ; m]`.
    """

    def __init__(self, cfg: DenoiserConfig, extra_frame_dim: int = 0) -> None:
        super().__init__()
        d = cfg.latent_dim
        self.frame_in = nn.Linear(2 * cfg.feature_dim + extra_frame_dim, d)
        self.time_mlp = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, d))
        self.text_in = nn.Linear(cfg.text_dim, d)
        self.null_text = nn.Parameter(torch.zeros(cfg.text_dim))
        self.register_buffer("positions", sinusoidal_encoding(torch.arange(cfg.max_frames + PREFIX_TOKENS), d),
                             persistent=False)
        self.dropout = nn.Dropout(cfg.dropout)

    def forward(self, xt: torch.Tensor, t: torch.Tensor, cond: dict,
                extra: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        frames = [impose(xt, cond), cond["known_mask"]] + ([extra] if extra is not None else [])
        text = cond["text"]
        dropped = cond.get(TEXT_DROPPED)
        if dropped is not None:
            text = torch.where(dropped[:, None], self.null_text.expand_as(text), text)
        tokens = torch.cat([
            self.time_mlp(sinusoidal_encoding(t, self.positions.shape[1]))[:, None],
            self.text_in(text)[:, None],
            self.frame_in(torch.cat(frames, dim=-1)),
        ], dim=1)
        tokens = self.dropout(tokens + self.positions[: tokens.shape[1]])
        prefix_valid = torch.ones(xt.shape[0], PREFIX_TOKENS, dtype=torch.bool, device=xt.device)
        padding = ~torch.cat([prefix_valid, cond["valid"]], dim=1)
        return tokens, padding


def encoder_layers(cfg: DenoiserConfig) -> nn.ModuleList:
    """`num_layers` pre-built transformer encoder layers (GELU, batch first)."""
    return nn.ModuleList(
        nn.TransformerEncoderLayer(cfg.latent_dim, cfg.num_heads, cfg.ff_dim, cfg.dropout,
                                   activation="gelu", batch_first=True)
        for _ in range(cfg.num_layers)
    )


class MotionDenoiser(nn.Module):
    """Predicts x0 (B, N, D) from x_t; optional per-layer residuals (ControlNet) and per-frame
    extra features (TRACE-style single network)."""

    def __init__(self, cfg: DenoiserConfig, extra_frame_dim: int = 0) -> None:
        super().__init__()
        self.cfg = cfg
        self.embedding = MotionEmbedding(cfg, extra_frame_dim)
        self.layers = encoder_layers(cfg)
        self.head = nn.Linear(cfg.latent_dim, cfg.feature_dim)

    def forward(self, xt: torch.Tensor, t: torch.Tensor, cond: dict, extra: torch.Tensor | None = None,
                residuals: list[torch.Tensor] | None = None) -> torch.Tensor:
        h, padding = self.embedding(xt, t, cond, extra)
        for i, layer in enumerate(self.layers):
            h = layer(h, src_key_padding_mask=padding)
            if residuals is not None:
                h = h + residuals[i]
        return self.head(h[:, PREFIX_TOKENS:])

    def prepare(self, cond: dict) -> dict:
        """Per-sequence work done once before sampling (nothing for the base)."""
        return cond
