"""Test-time guidance objectives of the predicted x0 (paper §3.1-3.4): goal reaching J_g,
2-D floor collision J_c and 3-D chair penetration J_p.

Each objective maps predicted motions in metres (navigation roots (B, N, 5) or 268-d
interaction vectors (B, N, 268), canonical frame) to per-sample costs (B,). Weighted objectives
(`GuidanceTerm`) become the sampler's hook `model.diffusion.objective_guidance` on normalised x0
(`x0_guidance`: the paper's gradient through the denoiser, skipping the final step) or its x0
correction (`x0_descent`: a step on x0 itself, in metres, at every step).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
import trimesh

from model.body import interaction_to_joints, proxy_points
from model.config import FloorCropConfig
from model.diffusion import X0Correction, X0Guidance, objective_guidance
from model.scene import pelvis_floor_depth
from sampaug.sdf import ChairSDF, GridSDFBatch, MeshSDFBatch, compute_chair_sdf

Objective = Callable[[torch.Tensor], torch.Tensor]


def last_frames(motion: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
    """(B, D) the last valid frame of each motion (B, N, D)."""
    return motion[torch.arange(len(motion), device=motion.device), lengths.to(motion.device) - 1]


def nav_goal_objective(goal: torch.Tensor, lengths: torch.Tensor) -> Objective:
    """J_g of navigation: squared distance of the last frame's pelvis xz and heading (cos, sin)
    to the goal roots (B, 5)."""

    def objective(root: torch.Tensor) -> torch.Tensor:
        diff = last_frames(root, lengths)[:, [0, 2, 3, 4]] - goal[:, [0, 2, 3, 4]].to(root)
        return (diff ** 2).sum(-1)

    return objective


def interaction_goal_objective(goal: torch.Tensor, lengths: torch.Tensor) -> Objective:
    """J_g of interactions: squared distance of the last frame's pelvis `[x, y, z, sin, cos]`
    to the goal values (B, 5, interaction layout)."""

    def objective(vector: torch.Tensor) -> torch.Tensor:
        return ((last_frames(vector, lengths)[:, :5] - goal.to(vector)) ** 2).sum(-1)

    return objective


def floor_collision_objective(distance: torch.Tensor, valid: torch.Tensor, crop: FloorCropConfig) -> Objective:
    """J_c: per sample, the mean over valid frames of the pelvis's distance off the walkable
    floor, from the crops' `outside_distance` maps (B, 1, S, S)."""
    weight = valid.to(torch.float32)

    def objective(root: torch.Tensor) -> torch.Tensor:
        depth = pelvis_floor_depth(distance.to(root), root, crop)
        return (depth * weight.to(root)).sum(-1) / weight.sum(-1).clamp(min=1.0).to(root)

    return objective


def chair_sdf(meshes: Sequence[trimesh.Trimesh], resolution: int = 48, padding: float = 0.3) -> GridSDFBatch:
    """The differentiable signed-distance grids (negative inside) of watertight chair meshes, in
    the meshes' own frame, built once from the exact distance (`sampaug.sdf`)."""
    sdfs: list[ChairSDF] = [compute_chair_sdf(mesh, f"chair{i}", resolution, padding) for i, mesh in enumerate(meshes)]
    return GridSDFBatch.from_chairs(sdfs)


def penetration_objective(sdf: GridSDFBatch | MeshSDFBatch, canonical_to_chair: torch.Tensor, valid: torch.Tensor,
                          scale: torch.Tensor | None = None, margin: float = 0.0) -> Objective:
    """J_p: per sample, the mean over the valid frames of the summed depths (m) beyond `margin`
    of the body-proxy points inside its chair (a sum, so that a few penetrating points among
    hundreds still weigh). The points are posed on the joints of the interaction vectors and
    moved into the chair's SDF frame by each sample's `canonical_to_chair` (B, 4, 4), where a
    distance times the sample's `scale` (B,; None: 1) is metres; `sdf` holds one chair for all
    samples or one per sample."""
    weight = valid.to(torch.float32)
    used = int(valid.sum(-1).max())  # frames past every sample's end need no points

    def objective(vector: torch.Tensor) -> torch.Tensor:
        vector, w = vector[:, :used], weight[:, :used]
        points = proxy_points(interaction_to_joints(vector))  # (B, N, P, 3)
        matrix = canonical_to_chair.to(vector)
        local = points @ matrix[:, None, :3, :3].transpose(-1, -2) + matrix[:, None, None, :3, 3]
        batch, frames, count, _ = local.shape
        distance, _ = sdf.sample(local.reshape(len(sdf.model_ids), -1, 3).to(sdf.dtype))
        distance = distance.reshape(batch, frames, count).to(vector)
        if scale is not None:
            distance = distance * scale.to(vector)[:, None, None]
        depth = torch.relu(-distance - margin).sum(-1)
        w = w.to(depth)
        return (depth * w).sum(-1) / w.sum(-1).clamp(min=1.0)

    return objective


@dataclass(frozen=True)
class GuidanceTerm:
    """One weighted objective of the test-time guidance (on motions in metres).

    `through_network` (the paper's form, `x0_guidance`): x~0 = x^0 - w * grad_{x_t} J(x^0),
    differentiated through the denoiser, at every step but the last; the goal term needs it,
    since its cost sits on an imposed frame and only the network carries it to the frames
    before. Otherwise (`x0_descent`): a gradient step of w * J on the predicted x0 itself, in
    metres, at every step including the last. The chair penetration J_p is such a term: through
    the network it barely moved the limbs, and without the last step the network's final
    prediction put back most of what the earlier steps had pushed out (docs/results.md).
    """

    weight: float
    objective: Objective
    through_network: bool = True


def x0_guidance(terms: Sequence[GuidanceTerm], mean: torch.Tensor, std: torch.Tensor) -> X0Guidance | None:
    """The sampler hook of the weighted sum of the through-network `terms` on normalised x0
    (`x * std + mean`); None when none has a positive weight."""
    used = [term for term in terms if term.through_network and term.weight > 0]
    if not used:
        return None

    def total(x0: torch.Tensor) -> torch.Tensor:
        motion = x0 * std.to(x0) + mean.to(x0)
        return sum(term.weight * term.objective(motion) for term in used)

    return objective_guidance(total, 1.0)


def x0_descent(terms: Sequence[GuidanceTerm], mean: torch.Tensor, std: torch.Tensor,
               channels: slice = slice(None)) -> X0Correction | None:
    """The sampler's x0 correction of the direct `terms`: at every step, the final one included,
    one step down the gradient of their weighted sum w.r.t. the motion in its own units
    (metres), on `channels` of the motion only (e.g. the pose about the pelvis, leaving the
    pelvis trajectory to the goal term); None when none has a positive weight.

    The step is taken in metres, not in normalised units, where it would be scaled per channel
    by the squared spread of the data and be dominated by the pelvis's position in the room."""
    used = [term for term in terms if not term.through_network and term.weight > 0]
    if not used:
        return None

    def correction(x0: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        with torch.enable_grad():
            motion = (x0.detach() * std.to(x0) + mean.to(x0)).requires_grad_(True)
            grad, = torch.autograd.grad(sum(term.weight * term.objective(motion).sum() for term in used), motion)
        step = torch.zeros_like(grad)
        step[..., channels] = grad[..., channels]
        return x0 - step / std.to(x0)

    return correction


def objective_values(terms: dict[str, Objective], motion: np.ndarray | torch.Tensor) -> dict[str, float]:
    """Each objective's mean over the batch of `motion` (metres), for reports."""
    motion = torch.as_tensor(np.asarray(motion, np.float32))
    with torch.no_grad():
        return {name: float(f(motion).mean()) for name, f in terms.items()}
