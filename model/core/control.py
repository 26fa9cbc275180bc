"""The ControlNet pattern shared by the branches on a frozen base (OmniControl, paper §3.3-3.4):
a trainable copy of the base's embedding and layers whose frame tokens also receive a per-frame
signal, each copied layer's output entering the base after the same layer through a
zero-initialised linear, so the branch starts as the base."""

from __future__ import annotations

import copy

import torch
from torch import nn

from model.core.denoiser import PREFIX_TOKENS, MotionDenoiser, frames_to_tokens


class ControlBranch(nn.Module):
    """Trainable copy of `base` (whose own weights stay as given) steered by a signal.

    Args:
        base: the denoiser the branch controls.
        signal_dim: channels of the per-frame signal added to the copy's frame tokens.
    """

    def __init__(self, base: MotionDenoiser, signal_dim: int) -> None:
        super().__init__()
        latent = base.cfg.latent_dim
        # The copies train even when the base they come from is frozen.
        self.branch_embedding = copy.deepcopy(base.embedding).requires_grad_(True)
        self.branch_layers = copy.deepcopy(base.layers).requires_grad_(True)
        self.frames_per_token = base.cfg.frames_per_token
        self.signal_in = nn.Linear(self.frames_per_token * signal_dim, latent)
        self.zero_linears = nn.ModuleList(nn.Linear(latent, latent) for _ in base.layers)
        for linear in self.zero_linears:
            nn.init.zeros_(linear.weight)
            nn.init.zeros_(linear.bias)

    def residuals(self, xt: torch.Tensor, t: torch.Tensor, cond: dict, signal: torch.Tensor) -> list[torch.Tensor]:
        """The per-layer residuals into the base for frame signal (B, N, signal_dim)."""
        h, padding, _ = self.branch_embedding(xt, t, cond)
        signal = frames_to_tokens(signal * cond["valid"][..., None], self.frames_per_token)
        h = torch.cat([h[:, :PREFIX_TOKENS], h[:, PREFIX_TOKENS:] + self.signal_in(signal)], dim=1)
        out = []
        for layer, zero in zip(self.branch_layers, self.zero_linears):
            h = layer(h, src_key_padding_mask=padding)
            out.append(zero(h))
        return out
