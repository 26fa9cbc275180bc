"""Lifting by guidance (OmniControl's in-painting, the paper's Table 4): the body's root is not
imposed; the network reads the given path as its condition and a trajectory objective pulls its
pelvis towards the path at every denoising step, so the body's own pelvis follows the path
softly and may leave it (`model.body.lift`'s "guide"; "impose" is PriorMDM's, the paper's main
pipeline).

OmniControl has two parts: a ControlNet branch that reads the control signal (its "realism
guidance") and a gradient of the controlled joints' distance to their targets (its "spatial
guidance"); its output pelvis is the network's. Here the body-base's lifting condition is the
first part: the path's root values are the network's known input (`cond["known"]` under the
lifting mask), as a hint, but the sampler does not write them into x0 or the sample. The second
is `trajectory_descent`: a gradient step of the weighted objective on the predicted x0 itself, in
metres, at every step including the last, each frame's whole body moved with its pelvis.

Why on x0 and not through the denoiser (`model.core.guidance.x0_guidance`): the `small`
body-base does not read its noisy input (with no condition, its pelvis prediction for 8
Loco-3D-FRONT test motions misses the clean pelvis by 1.01 m whether x_t is that pelvis at
t = 0 or noised at t = 300), so a gradient through it moves nothing that lasts: with no
condition, through-network guidance left the pelvis 1.4 m from the path at best (weights 30 and
100, 10 steps; 2.4-2.5 m at 300 and 1000), and under the lifting condition the root's input is
the known path, whose gradient with respect to x_t is zero. A step on x0 moves the body itself,
the last step included; the weight sets how far (see `InpaintingConfig`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch

from model.body.sampling import BodyRequest, BodySampleConfig, GeneratedBody, GuidanceTerms, generate_bodies
from model.core.checkpoint import TrainedModel
from model.core.data import Progress
from model.core.diffusion import X0Correction
from model.core.guidance import Objective
from model.core.text import TextEncoder
from motion.features import RIC, ROOT_Y
from motion.root import ROOT_DIM

Inpainting = Literal["impose", "guide"]
INPAINTING_MODES: tuple[str, ...] = ("impose", "guide")
# Weight of the trajectory objective in "guide" lifting (`InpaintingConfig.trajectory_weight`).
# On 8 Loco-3D-FRONT test paths (117 frames on average) lifted by `make train`'s body-base at 10
# steps under the path condition: mean pelvis distance to the path 0.090 m at weight 0, 0.082 at
# 5, 0.056 at 20, 0.017 at 50 (text only: 4.05, 1.70 and 0.32 m).
TRAJECTORY_WEIGHT = 20.0


@dataclass
class InpaintingConfig:
    """How a lifted body follows its trajectory.

    Args:
        inpainting: "impose" (PriorMDM's, the paper's main pipeline: the trajectory's root values
            are imposed at every denoising step, the pelvis is the trajectory) or "guide"
            (OmniControl's, the paper's Table 4 row: nothing is imposed, the trajectory objective
            pulls the pelvis towards the path at every step; the body's own pelvis is the output).
        trajectory_weight: "guide": weight w of the trajectory objective J (per frame the squared
            distance, m^2, of the pelvis xz and height to the path, mean over the frames), a step
            of w * grad J on the predicted x0 at every step: 2 * w / n of each frame's miss for a
            motion of n frames, at most the whole miss (0: no pull).
        path_condition: "guide": the body-base reads the path as its lifting condition (the role
            of OmniControl's ControlNet hint), without it being imposed; off: text only, the path
            reaching the body by the trajectory objective alone.
    """

    inpainting: Inpainting = "impose"
    trajectory_weight: float = TRAJECTORY_WEIGHT
    path_condition: bool = True


def trajectory_objective(target: torch.Tensor, valid: torch.Tensor) -> Objective:
    """Per sample, the mean over its valid frames of the squared distance (m^2) of the pelvis
    (x, y, z: xz and height, the first 3 values of 268-d interaction vectors) to `target`
    (B, N, 3) pelvis positions of the given path; `valid` (B, N) bool."""
    weight = valid.to(torch.float32)

    def objective(vector: torch.Tensor) -> torch.Tensor:
        squared = ((vector[..., :3] - target.to(vector)) ** 2).sum(-1)
        w = weight.to(vector)
        return (squared * w).sum(-1) / w.sum(-1).clamp(min=1.0)

    return objective


def translation_steps(vector: torch.Tensor, step: torch.Tensor) -> torch.Tensor:
    """(B, N, 268) interaction vectors (metres) with each frame's whole body moved by `step`
    (B, N, 3): the pelvis xz and height, and the joints' heights with it (HumanML3D's `ric`
    heights and the root height are absolute, its xz offsets are relative to the pelvis)."""
    out = vector.clone()
    out[..., :3] = vector[..., :3] + step
    for index in (*range(ROOT_DIM + RIC.start + 1, ROOT_DIM + RIC.stop, 3), ROOT_DIM + ROOT_Y.start):
        out[..., index] = vector[..., index] + step[..., 1]
    return out


def trajectory_descent(target: torch.Tensor, valid: torch.Tensor, weight: float, mean: torch.Tensor,
                       std: torch.Tensor) -> X0Correction:
    """The sampler's x0 correction of "guide" lifting (on normalised x0): at every step, the final
    one included, each frame's body moved down the gradient of `weight` times the trajectory
    objective (`trajectory_objective` towards `target` (B, N, 3)), in metres: by
    2 * weight / n of its pelvis's miss for a motion of n frames (capped at the whole miss)."""
    objective = trajectory_objective(target, valid)
    frames = valid.sum(-1).clamp(min=1).to(torch.float32)
    # The step is w * grad J = 2 w / n * miss; a pull past the path would be no guidance.
    cap = (frames / (2.0 * weight)).clamp(max=1.0) if weight > 0 else torch.ones_like(frames)

    def correction(x0: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        motion = x0 * std + mean
        with torch.enable_grad():
            pelvis = motion[..., :3].detach().requires_grad_(True)
            grad, = torch.autograd.grad(weight * objective(torch.cat([pelvis, motion[..., 3:]], -1)).sum(), pelvis)
        step = -grad * cap.to(grad)[:, None, None]
        return (translation_steps(motion, step) - mean) / std

    return correction


def generate_guided_bodies(trained: TrainedModel, requests: Sequence[BodyRequest], cfg: BodySampleConfig,
                           text_encoder: TextEncoder, weight: float, guidance: GuidanceTerms | None = None,
                           condition: bool = True, progress: Progress | None = None) -> list[GeneratedBody]:
    """The motions of lifting `requests` (known: a path's lifting values, `model.body.lift.lifting_known`)
    from a body-base checkpoint with nothing imposed: the network reads the known values as its
    condition when `condition` (else text only), each frame's body is pulled towards the path's
    pelvis by `trajectory_descent` with `weight` (0: none) at every step, the feet are planted
    (`cfg.foot_planting`) and the body put on the skeleton (`model.body.sampling.generate_bodies`
    with `impose` off); `guidance` adds other test-time terms (through the denoiser, or direct
    steps on the pose)."""
    mean, std = trained.mean.to(cfg.device), trained.std.to(cfg.device)
    if not condition:
        requests = [dataclasses.replace(r, mask=np.zeros_like(r.mask)) for r in requests]

    def pull(chunk: Sequence[BodyRequest], valid: torch.Tensor) -> list[X0Correction]:
        if weight <= 0:
            return []
        target = torch.zeros(*valid.shape, 3, device=valid.device)
        for row, request in enumerate(chunk):
            target[row, :len(request.known)] = torch.from_numpy(np.asarray(request.known, np.float32)[:, :3])
        return [trajectory_descent(target, valid, weight, mean, std)]

    return generate_bodies(trained, requests, cfg, text_encoder, guidance, progress, impose=False, corrections=pull)
