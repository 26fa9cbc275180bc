"""The object-aware branch of the full body (paper §3.4): a `ControlBranch` on the frozen
body-base whose per-frame signal is an MLP of `[B^n ; B_O]`.

`B_O` are the chair's BPS distances (the shards' `bps_object`, first `basis_points` of the
manifest's basis, centred at `bps_center`, canonical frame); `B^n` are the distances from the
same points to the nearest joint of frame n, recomputed at every denoising step from the noisy
input's joints (`model.body.joints.interaction_to_joints` with the imposed values), so the branch sees
where the body is relative to the chair and the gradient flows through them.

Extra condition keys: `bps_object` (B, K) metres, `bps_center` (B, 3) canonical metres.
"""

from __future__ import annotations

import torch
from torch import nn

from model.body.joints import interaction_to_joints
from model.core.config import ObjectConfig
from model.core.control import ControlBranch
from model.core.denoiser import MotionDenoiser, impose
from model.core.diffusion import once_per_pair


def body_bps(basis: torch.Tensor, center: torch.Tensor, joints: torch.Tensor) -> torch.Tensor:
    """(B, N, K) distance from each basis point (K, 3), centred at `center` (B, 3), to the
    nearest joint of each frame of `joints` (B, N, J, 3)."""
    batch, frames, num_joints, _ = joints.shape
    points = (basis[None] + center[:, None]).to(joints.dtype)
    points = points[:, None].expand(batch, frames, -1, -1).reshape(batch * frames, -1, 3)
    distances = torch.cdist(points, joints.reshape(batch * frames, num_joints, 3))
    return distances.amin(dim=-1).reshape(batch, frames, -1)


class ObjectDenoiser(nn.Module):
    """Frozen body-base steered by the object branch.

    Args:
        base: the body-base denoiser (frozen by the caller).
        cfg: branch sizes.
        basis: (K, 3) basis points relative to the chair centre (zeros until a checkpoint's
            buffer is loaded).
        mean, std: (268,) the base's normalisation, to recover the noisy joints in metres.
    """

    def __init__(self, base: MotionDenoiser, cfg: ObjectConfig, basis: torch.Tensor, mean: torch.Tensor,
                 std: torch.Tensor) -> None:
        super().__init__()
        self.base = base
        self.register_buffer("basis", torch.as_tensor(basis, dtype=torch.float32).clone())
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32).clone())
        self.register_buffer("std", torch.as_tensor(std, dtype=torch.float32).clone())
        points = len(self.basis)
        self.signal = nn.Sequential(nn.Linear(2 * points, cfg.hidden_dim), nn.SiLU(),
                                    nn.Linear(cfg.hidden_dim, cfg.hidden_dim))
        self.control = ControlBranch(base, cfg.hidden_dim)

    def frame_signal(self, xt: torch.Tensor, cond: dict) -> torch.Tensor:
        """(B, N, 2K) `[B^n ; B_O]` of the noisy input."""
        joints = interaction_to_joints(impose(xt, cond) * self.std + self.mean)
        human = body_bps(self.basis, cond["bps_center"], joints)
        chair = cond["bps_object"][:, None].to(human.dtype).expand_as(human)
        return torch.cat([human, chair], dim=-1)

    def forward(self, xt: torch.Tensor, t: torch.Tensor, cond: dict) -> torch.Tensor:
        # B^n reads the noisy body, not the text: once for both halves of a classifier-free pair.
        signal = once_per_pair(lambda x, c: self.signal(self.frame_signal(x, c)), xt, cond)
        residuals = self.control.residuals(xt, t, cond, signal)
        return self.base(xt, t, cond, residuals=residuals)

    def prepare(self, cond: dict) -> dict:
        """The base's (B^n changes at every step)."""
        return self.base.prepare(cond)
