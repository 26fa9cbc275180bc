"""Joints of 268-d interaction vectors in torch, differentiable (paper §3.4's B^n needs the
joints of every noisy sample at every denoising step).

An interaction vector is `[x, y, z, sin θ, cos θ]` of the pelvis in the canonical frame + the
263 HumanML3D features. HumanML3D's `ric` features hold each joint relative to the pelvis xz
(y absolute) in the heading frame, so the joints are the ric rotated by θ about +y and moved to
the pelvis xz. With the absolute root taken from the first 5 dims instead of integrating the
velocities, this equals `motion.features.features_to_joints` on consistent vectors.
"""

from __future__ import annotations

import torch

from motion.features import RIC
from motion.root import INTERACTION_DIM, ROOT_DIM
from motion.skeleton import NUM_JOINTS


def interaction_to_joints(vector: torch.Tensor) -> torch.Tensor:
    """(..., N, 268) interaction vectors -> (..., N, 22, 3) joints in the canonical frame.

    The heading is read from the (sin, cos) pair as given: a noisy pair off the unit circle
    scales the horizontal offsets, as the network's input does (no normalisation, so the map
    stays smooth at every step).
    """
    if vector.shape[-1] != INTERACTION_DIM:
        raise ValueError(f"interaction vectors need {INTERACTION_DIM} dims, got {tuple(vector.shape)}")
    pelvis = vector[..., :3]
    sin, cos = vector[..., 3:4], vector[..., 4:5]
    ric = vector[..., ROOT_DIM + RIC.start: ROOT_DIM + RIC.stop].reshape(*vector.shape[:-1], NUM_JOINTS - 1, 3)
    x, y, z = ric[..., 0], ric[..., 1], ric[..., 2]
    joints = torch.stack([cos * x + sin * z + pelvis[..., 0:1], y, cos * z - sin * x + pelvis[..., 2:3]], dim=-1)
    return torch.cat([pelvis[..., None, :], joints], dim=-2)
