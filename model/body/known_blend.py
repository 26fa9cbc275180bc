"""Offset blending of the known values (inertialization): the sampler imposes the known values
(a start pose, a goal pelvis) on their frames only, so where the network's x0 misses one, the
imposed frame is a jump (a first step of 0.19 m out of a walk, a last step of 0.25 m onto a
seat). This correction shifts the frames around each known value by the amount x0 misses it,
fading out over `frames` frames, so that the imposition meets a motion that already passes
through it.

For value c of frame n: x0[n, c] -= sum_k w(n - k) d[k, c] / max(1, sum_k w(n - k) m[k, c]),
with d = m * (x0 - known) the misses, m the known mask and w(j) = cos^2(pi j / (2 frames)) for
|j| < frames (1 at the known frame): an isolated known frame pulls its neighbours by the whole
miss there and less further away, a dense run of known values by their local mean miss.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from model.core.diffusion import X0Correction


def blend_weights(frames: int, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """(2 * frames - 1,) the fade w(j) for j = -(frames - 1) .. frames - 1."""
    offsets = torch.arange(-(frames - 1), frames, dtype=dtype)
    return torch.cos(0.5 * math.pi * offsets / frames) ** 2


def blend_known(x0: torch.Tensor, known: torch.Tensor, known_mask: torch.Tensor, valid: torch.Tensor,
                frames: int) -> torch.Tensor:
    """(B, N, D) x0 shifted towards the known values (see the module); padding is untouched."""
    if frames < 1:
        raise ValueError(f"blend frames must be >= 1, got {frames}")
    batch, num_frames, dim = x0.shape
    mask = known_mask.to(x0.dtype)
    miss = mask * (x0 - known)
    kernel = blend_weights(frames, x0.dtype).to(x0.device).view(1, 1, -1)

    def spread(values: torch.Tensor) -> torch.Tensor:
        flat = values.permute(0, 2, 1).reshape(batch * dim, 1, num_frames)
        return F.conv1d(flat, kernel, padding=frames - 1).reshape(batch, dim, num_frames).permute(0, 2, 1)

    shift = spread(miss) / spread(mask).clamp(min=1.0)
    return x0 - shift * valid[..., None].to(x0.dtype)


def known_blend_correction(known: torch.Tensor, known_mask: torch.Tensor, valid: torch.Tensor,
                           frames: int) -> X0Correction:
    """The sampler's x0 correction of `blend_known` (at every step)."""

    def correction(x0: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return blend_known(x0, known, known_mask, valid, frames)

    return correction
