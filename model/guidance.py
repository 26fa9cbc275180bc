"""Test-time guidance objectives of the predicted x0 (paper §3.1-3.4): goal reaching J_g,
2-D floor collision J_c and 3-D chair penetration J_p.

Each objective maps predicted motions in metres (navigation roots (B, N, 5) or 268-d
interaction vectors (B, N, 268), canonical frame) to per-sample costs (B,). `x0_guidance`
turns weighted objectives into the sampler's hook `model.diffusion.objective_guidance` on
normalised x0 (it skips the final step).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
import trimesh

from model.body import interaction_to_joints, proxy_points
from model.config import FloorCropConfig
from model.diffusion import X0Guidance, objective_guidance
from model.scene import pelvis_floor_depth
from sampaug.sdf import ChairSDF, GridSDFBatch, compute_chair_sdf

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


def penetration_objective(sdf: GridSDFBatch, canonical_to_chair: torch.Tensor, valid: torch.Tensor,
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
        distance, _ = sdf.sample(local.reshape(len(sdf.model_ids), -1, 3).to(sdf.volumes.dtype))
        distance = distance.reshape(batch, frames, count).to(vector)
        if scale is not None:
            distance = distance * scale.to(vector)[:, None, None]
        depth = torch.relu(-distance - margin).sum(-1)
        w = w.to(depth)
        return (depth * w).sum(-1) / w.sum(-1).clamp(min=1.0)

    return objective


def x0_guidance(terms: Sequence[tuple[float, Objective]], mean: torch.Tensor, std: torch.Tensor) -> X0Guidance | None:
    """The sampler hook of the weighted sum of `terms` ((weight, objective in metres)) on
    normalised x0 (`x * std + mean`); None when no weight is positive."""
    used = [(w, f) for w, f in terms if w > 0]
    if not used:
        return None

    def total(x0: torch.Tensor) -> torch.Tensor:
        motion = x0 * std.to(x0) + mean.to(x0)
        return sum(w * f(motion) for w, f in used)

    return objective_guidance(total, 1.0)


def objective_values(terms: dict[str, Objective], motion: np.ndarray | torch.Tensor) -> dict[str, float]:
    """Each objective's mean over the batch of `motion` (metres), for reports."""
    motion = torch.as_tensor(np.asarray(motion, np.float32))
    with torch.no_grad():
        return {name: float(f(motion).mean()) for name, f in terms.items()}
