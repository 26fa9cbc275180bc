"""MDM-style transformer denoiser over frames of `[x~_t ; m]`, reused by every motion model.

Condition dict keys: `text` (B, text_dim) embeddings, `known` (B, N, D) clean values and
`known_mask` (B, N, D) in {0, 1} imposed on the input (x~_t = m * known + (1 - m) * x_t),
`valid` (B, N) bool (False on padding), optional `text_dropped` (B,) bool (null text).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from model.core.config import DenoiserConfig, RunConfig
from model.core.diffusion import TEXT_DROPPED, GaussianDiffusion

PREFIX_TOKENS = 2  # timestep, text
# Condition keys `MotionDenoiser.prepare` fills: `known_anchor` of the condition, once per sampling.
KNOWN_ANCHOR, KNOWN_GAPS = "known_anchor", "known_gaps"


def sinusoidal_encoding(position: torch.Tensor, dim: int, min_period: float = 0.0) -> torch.Tensor:
    """(..., dim) sine/cosine encoding of "Attention is all you need" at (...) positions; the
    sinusoids whose period is shorter than `min_period` (in position units) are zero."""
    freq = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32, device=position.device)
                     * (-math.log(10000.0) / dim))
    angle = position.to(torch.float32)[..., None] * freq
    keep = (2 * math.pi / freq >= min_period).to(torch.float32)
    return (torch.stack([torch.sin(angle), torch.cos(angle)], dim=-1) * keep[:, None]).flatten(-2)


def impose(xt: torch.Tensor, cond: dict) -> torch.Tensor:
    """x~_t = m * known + (1 - m) * x_t."""
    mask = cond["known_mask"]
    return mask * cond["known"] + (1 - mask) * xt


def known_anchor(cond: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """Where each frame stands between the known values of `cond`.

    Returns the (B, N, D) piecewise-linear interpolation of each feature between its known
    frames (held constant before the first and after the last; zero where a feature has none)
    and the (B, N, 2) gaps in frames to the previous and to the next frame with any known value
    (N where there is none).
    """
    known, mask = cond["known"], cond["known_mask"] > 0
    num_frames = known.shape[1]
    frames = torch.arange(num_frames, device=known.device).view(1, -1, 1)

    def neighbours(mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        index = frames.expand_as(mask)
        prev = torch.where(mask, index, -1).cummax(dim=1).values
        nxt = torch.where(mask, index, num_frames).flip(1).cummin(dim=1).values.flip(1)
        return prev, nxt

    prev, nxt = neighbours(mask)
    has_prev, has_next = prev >= 0, nxt < num_frames
    lo_index = torch.where(has_prev, prev, nxt).clamp(0, num_frames - 1)
    hi_index = torch.where(has_next, nxt, lo_index).clamp(0, num_frames - 1)
    lo, hi = known.gather(1, lo_index), known.gather(1, hi_index)
    weight = (frames - lo_index).to(known.dtype) / (hi_index - lo_index).clamp(min=1).to(known.dtype)
    anchor = torch.where(has_prev | has_next, lo + weight * (hi - lo), torch.zeros_like(known))
    prev, nxt = neighbours(mask.any(dim=-1, keepdim=True))
    gaps = torch.cat([torch.where(prev >= 0, frames - prev, num_frames),
                      torch.where(nxt < num_frames, nxt - frames, num_frames)], dim=-1)
    return anchor, gaps.to(known.dtype)


def frames_to_tokens(frames: torch.Tensor, frames_per_token: int) -> torch.Tensor:
    """(B, N, C) -> (B, ceil(N / k), k * C): each token the concatenation of its k frames, the
    last token's missing frames zero."""
    batch, num_frames, channels = frames.shape
    missing = -num_frames % frames_per_token
    if missing:
        frames = torch.cat([frames, frames.new_zeros(batch, missing, channels)], dim=1)
    return frames.reshape(batch, -1, frames_per_token * channels)


def cubic_bspline(u: torch.Tensor) -> torch.Tensor:
    """The uniform cubic B-spline kernel (support [-2, 2], sums to 1 over integer shifts)."""
    u = u.abs()
    return torch.where(u < 1, 2 / 3 - u ** 2 + u ** 3 / 2, torch.where(u < 2, (2 - u) ** 3 / 6, torch.zeros_like(u)))


def tokens_to_frames(values: torch.Tensor, frames_per_token: int, num_frames: int,
                     valid_tokens: torch.Tensor | None = None, interpolation: str = "linear") -> torch.Tensor:
    """(B, T, D) values at the token centres -> (B, num_frames, D): "linear" interpolation between
    neighbouring centres, or a "cubic" B-spline with the values as control points (continuous
    acceleration); the values are held before the first centre and after the last valid one, so
    padding never reaches a valid frame (`valid_tokens` (B, T) bool, a prefix of each row)."""
    if frames_per_token == 1:
        return values[:, :num_frames]
    if valid_tokens is not None:
        last = (valid_tokens.sum(dim=1) - 1).clamp(min=0)
        index = torch.minimum(torch.arange(values.shape[1], device=values.device)[None], last[:, None])
        values = values.gather(1, index[..., None].expand_as(values))
    if interpolation == "linear":
        frames = F.interpolate(values.transpose(1, 2), scale_factor=frames_per_token, mode="linear",
                               align_corners=False)
        return frames.transpose(1, 2)[:, :num_frames]
    if interpolation != "cubic":
        raise ValueError(f"unknown token interpolation {interpolation!r} (linear or cubic)")
    padded = torch.cat([values[:, :1], values[:, :1], values, values[:, -1:], values[:, -1:]], dim=1)
    centres = frames_per_token * torch.arange(-2, values.shape[1] + 2, device=values.device) + (frames_per_token - 1) / 2
    frames = torch.arange(num_frames, device=values.device, dtype=values.dtype)
    weight = cubic_bspline((frames[:, None] - centres[None]) / frames_per_token).to(values.dtype)
    return torch.einsum("nj,bjd->bnd", weight, padded)


def token_mean(frames: torch.Tensor, valid: torch.Tensor, frames_per_token: int) -> torch.Tensor:
    """(B, N, C) -> (B, ceil(N / k), C): the mean of each token's valid frames (0 where it has none)."""
    batch, _, channels = frames.shape
    weight = valid[..., None].to(frames.dtype)
    total = frames_to_tokens(frames * weight, frames_per_token).reshape(batch, -1, frames_per_token, channels)
    count = frames_to_tokens(weight, frames_per_token).sum(dim=-1, keepdim=True)
    return total.sum(dim=2) / count.clamp(min=1.0)


def token_valid(valid: torch.Tensor, frames_per_token: int) -> torch.Tensor:
    """(B, N) frame validity -> (B, T): a token is valid when any of its frames is."""
    return frames_to_tokens(valid[..., None].to(torch.uint8), frames_per_token).bool().any(dim=-1)


class MotionEmbedding(nn.Module):
    """Tokens `[timestep, text, frames...]` with positional encoding, and the padding mask.

    With `cfg.known_relative`, each frame's input also carries the interpolation of the known
    values at that frame and its frame gaps to the previous and next known frames, and its
    positional encoding is that of those two gaps (half the channels each) instead of its index:
    a frame then sees directly how far it is from the start and the goal it must meet.

    With `cfg.frames_per_token` k > 1 the (valid) frames' inputs are concatenated k at a time
    into one token (`frames_to_tokens`) and a token takes the positional encoding of its first
    frame.

    Args:
        cfg: sizes.
        extra_frame_dim: channels of per-frame features concatenated to `[x~_t ; m]`.
    """

    def __init__(self, cfg: DenoiserConfig, extra_frame_dim: int = 0) -> None:
        super().__init__()
        d = cfg.latent_dim
        self.cfg = cfg
        relative_dim = cfg.feature_dim + 2 if cfg.known_relative else 0
        self.frame_in = nn.Linear(cfg.frames_per_token * (2 * cfg.feature_dim + relative_dim + extra_frame_dim), d)
        self.time_mlp = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, d))
        self.text_in = nn.Linear(cfg.text_dim, d)
        self.null_text = nn.Parameter(torch.zeros(cfg.text_dim))
        self.register_buffer("positions", sinusoidal_encoding(torch.arange(PREFIX_TOKENS), d),
                             persistent=False)
        self.dropout = nn.Dropout(cfg.dropout)

    def forward(self, xt: torch.Tensor, t: torch.Tensor, cond: dict, extra: torch.Tensor | None = None
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """Tokens (B, 2 + T, d) (T = N frames / `cfg.frames_per_token`, rounded up), padding
        mask (B, 2 + T) and the known-value anchor (B, N, D), None unless `cfg.known_relative`."""
        frames = [impose(xt, cond), cond["known_mask"]]
        batch, num_frames = xt.shape[:2]
        stride = self.cfg.frames_per_token
        num_tokens = -(-num_frames // stride)
        # Frame token j at the position of its first frame (MDM: index j + 2 after the prefix).
        frame_positions = sinusoidal_encoding(PREFIX_TOKENS + stride * torch.arange(num_tokens, device=xt.device),
                                              self.positions.shape[1], self.cfg.min_period)
        positions = torch.cat([self.positions[:PREFIX_TOKENS], frame_positions]).expand(batch, -1, -1)
        anchor = None
        if self.cfg.known_relative:
            anchor, gaps = (cond[KNOWN_ANCHOR], cond[KNOWN_GAPS]) if KNOWN_ANCHOR in cond else known_anchor(cond)
            # "No known frame on that side" as max_frames, not this batch's padded length.
            gaps = torch.where(gaps >= num_frames, float(self.cfg.max_frames), gaps)
            frames += [anchor, gaps / self.cfg.max_frames]
            half = positions.shape[-1] // 2
            gaps = gaps[:, ::stride]
            positions = torch.cat([positions[:, :PREFIX_TOKENS], torch.cat(
                [sinusoidal_encoding(gaps[..., 0], half, self.cfg.min_period),
                 sinusoidal_encoding(gaps[..., 1], half, self.cfg.min_period)], dim=-1)], dim=1)
        if extra is not None:
            frames.append(extra)
        text = cond["text"]
        dropped = cond.get(TEXT_DROPPED)
        if dropped is not None:
            text = torch.where(dropped[:, None], self.null_text.expand_as(text), text)
        tokens = torch.cat([
            self.time_mlp(sinusoidal_encoding(t, self.positions.shape[1]))[:, None],
            self.text_in(text)[:, None],
            self.frame_in(frames_to_tokens(torch.cat(frames, dim=-1) * cond["valid"][..., None], stride)),
        ], dim=1)
        tokens = self.dropout(tokens + positions)
        prefix_valid = torch.ones(batch, PREFIX_TOKENS, dtype=torch.bool, device=xt.device)
        padding = ~torch.cat([prefix_valid, token_valid(cond["valid"], stride)], dim=1)
        return tokens, padding, anchor


def encoder_layers(cfg: DenoiserConfig) -> nn.ModuleList:
    """`num_layers` pre-built transformer encoder layers (GELU, batch first)."""
    return nn.ModuleList(
        nn.TransformerEncoderLayer(cfg.latent_dim, cfg.num_heads, cfg.ff_dim, cfg.dropout,
                                   activation="gelu", batch_first=True)
        for _ in range(cfg.num_layers)
    )


class MotionDenoiser(nn.Module):
    """Predicts x0 (B, N, D) from x_t; optional per-layer residuals (ControlNet) and per-frame
    extra features (TRACE-style single network). With `cfg.known_relative` the head predicts the
    offset of x0 from the interpolation of the known values (see `MotionEmbedding`); with
    `cfg.frames_per_token` > 1 it predicts one value per token, interpolated to the frames; with
    `cfg.xt_skip` it corrects the noisy input (see `DenoiserConfig`), which needs the training
    schedule's `alphas_cumprod` (T,)."""

    def __init__(self, cfg: DenoiserConfig, extra_frame_dim: int = 0,
                 alphas_cumprod: Sequence[float] | None = None) -> None:
        super().__init__()
        self.cfg = cfg
        self.embedding = MotionEmbedding(cfg, extra_frame_dim)
        self.layers = encoder_layers(cfg)
        self.head = nn.Linear(cfg.latent_dim, cfg.feature_dim)
        if cfg.xt_skip and alphas_cumprod is None:
            raise ValueError("a denoiser with xt_skip needs the schedule's alphas_cumprod")
        self.register_buffer("alphas_cumprod", torch.as_tensor(
            alphas_cumprod if cfg.xt_skip else [], dtype=torch.float32), persistent=False)

    def forward(self, xt: torch.Tensor, t: torch.Tensor, cond: dict, extra: torch.Tensor | None = None,
                residuals: list[torch.Tensor] | None = None) -> torch.Tensor:
        h, padding, anchor = self.embedding(xt, t, cond, extra)
        for i, layer in enumerate(self.layers):
            h = layer(h, src_key_padding_mask=padding)
            if residuals is not None:
                h = h + residuals[i]
        values = self.head(h[:, PREFIX_TOKENS:])
        if self.cfg.xt_skip:
            values = self.skip(values, xt, t, cond, anchor)
        out = tokens_to_frames(values, self.cfg.frames_per_token, xt.shape[1],
                               ~padding[:, PREFIX_TOKENS:], self.cfg.token_interpolation)
        return out if anchor is None else anchor + out

    def skip(self, head: torch.Tensor, xt: torch.Tensor, t: torch.Tensor, cond: dict,
             anchor: torch.Tensor | None) -> torch.Tensor:
        """Token values sqrt(abar) * P((1 - m) * (x_t - sqrt(abar) * a)) + sqrt(1 - abar) * head."""
        abar = self.alphas_cumprod[t].reshape(-1, 1, 1)
        residual = xt if anchor is None else xt - abar.sqrt() * anchor
        residual = residual * (1 - cond["known_mask"])
        return abar.sqrt() * token_mean(residual, cond["valid"], self.cfg.frames_per_token) + (1 - abar).sqrt() * head

    def prepare(self, cond: dict) -> dict:
        """Per-sequence work done once before sampling: with `cfg.known_relative`, the known
        values' anchor and gaps (`known_anchor`), which only the known values decide."""
        if not self.cfg.known_relative:
            return cond
        anchor, gaps = known_anchor(cond)
        return {**cond, KNOWN_ANCHOR: anchor, KNOWN_GAPS: gaps}


def build_denoiser(cfg: RunConfig, extra_frame_dim: int = 0) -> MotionDenoiser:
    """A `MotionDenoiser` of `cfg.denoiser` on `cfg.diffusion`'s training schedule."""
    return MotionDenoiser(cfg.denoiser, extra_frame_dim,
                          GaussianDiffusion.cosine(cfg.diffusion.num_steps).alphas_cumprod)
