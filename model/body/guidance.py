"""The full body's test-time objectives (paper §3.4): goal reaching J_g and chair penetration J_p,
on 268-d interaction vectors (B, N, 268) in metres (see `model.core.guidance` for how they are
applied)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
import trimesh

from model.body.joints import interaction_to_joints, proxy_points
from model.core.guidance import Objective, last_frames
from sampaug.sdf import ChairSDF, GridSDFBatch, MeshSDFBatch, compute_chair_sdf


def interaction_goal_objective(goal: torch.Tensor, lengths: torch.Tensor) -> Objective:
    """J_g of interactions: squared distance of the last frame's pelvis `[x, y, z, sin, cos]`
    to the goal values (B, 5, interaction layout)."""

    def objective(vector: torch.Tensor) -> torch.Tensor:
        return ((last_frames(vector, lengths)[:, :5] - goal.to(vector)) ** 2).sum(-1)

    return objective


def chair_sdf(meshes: Sequence[trimesh.Trimesh], resolution: int = 48, padding: float = 0.3) -> GridSDFBatch:
    """The differentiable signed-distance grids (negative inside) of watertight chair meshes, in
    the meshes' own frame, built once from the exact distance (`sampaug.sdf`)."""
    sdfs: list[ChairSDF] = [compute_chair_sdf(mesh, f"chair{i}", resolution, padding) for i, mesh in enumerate(meshes)]
    return GridSDFBatch.from_chairs(sdfs)


def _placed_points(vector: torch.Tensor, canonical_to_mesh: torch.Tensor) -> torch.Tensor:
    """(B, N, P, 3) body-proxy points of interaction vectors (B, N, 268) in each sample's mesh
    frame (`canonical_to_mesh` (B, 4, 4))."""
    points = proxy_points(interaction_to_joints(vector))
    matrix = canonical_to_mesh.to(vector)
    return points @ matrix[:, None, :3, :3].transpose(-1, -2) + matrix[:, None, None, :3, 3]


def _frame_mean(depth: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    weight = weight.to(depth)
    return (depth * weight).sum(-1) / weight.sum(-1).clamp(min=1.0)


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
        local = _placed_points(vector[:, :used], canonical_to_chair)
        batch, frames, count, _ = local.shape
        distance, _ = sdf.sample(local.reshape(len(sdf.model_ids), -1, 3).to(sdf.dtype))
        distance = distance.reshape(batch, frames, count).to(vector)
        if scale is not None:
            distance = distance * scale.to(vector)[:, None, None]
        return _frame_mean(torch.relu(-distance - margin).sum(-1), weight[:, :used])

    return objective


def furniture_penetration_objective(sdf: MeshSDFBatch, canonical_to_world: torch.Tensor, valid: torch.Tensor,
                                    margin: float = 0.0) -> Objective:
    """J_p against a whole room: per sample, the mean over the valid frames of the summed depths
    (m) beyond `margin` of the body-proxy points inside any of the world-placed watertight
    meshes of `sdf` (the furniture beside a walk), every sample against every mesh;
    `canonical_to_world` (B, 4, 4)."""
    weight = valid.to(torch.float32)
    used = int(valid.sum(-1).max())
    meshes = len(sdf.model_ids)

    def objective(vector: torch.Tensor) -> torch.Tensor:
        world = _placed_points(vector[:, :used], canonical_to_world)
        batch, frames, count, _ = world.shape
        distance, _ = sdf.sample(world.reshape(1, -1, 3).expand(meshes, -1, -1).to(sdf.dtype))
        depth = torch.relu(-distance.to(vector) - margin).sum(0).reshape(batch, frames, count).sum(-1)
        return _frame_mean(depth, weight[:, :used])

    return objective


# HumanML3D joints of the feet: ankles and toes (left, right), and the heights (m) above the floor
# below which they count as down. Measured on the SAMP augmentation's last 10 frames: standing up
# ends with ankles at a median 0.09 m (95th percentile 0.15), toes 0.02 (0.075); sitting down
# ends with ankles at 0.08, toes 0.02 (95th percentile 0.27 and 0.15: some sit with a leg up).
FEET = (7, 8, 10, 11)
PLANTED_HEIGHT = torch.tensor([0.1, 0.1, 0.05, 0.05])


def feet_on_floor_objective(lengths: torch.Tensor, frames: int, floor_height: torch.Tensor | float = 0.0) -> Objective:
    """Feet down at the end of an interaction: per sample, the mean over its last `frames` valid
    frames of the summed heights (m) of the ankles and toes above their planted heights over
    the canonical floor (y = `floor_height`, per sample (B,) or one), so a sitting or standing
    person ends with both feet on the floor instead of a leg raised."""

    def objective(vector: torch.Tensor) -> torch.Tensor:
        joints = interaction_to_joints(vector)
        index = torch.arange(vector.shape[1], device=vector.device)[None]
        end = lengths.to(vector.device)[:, None]
        weight = ((index < end) & (index >= end - frames)).to(vector)
        floor = torch.as_tensor(floor_height, dtype=vector.dtype, device=vector.device).reshape(-1, 1, 1)
        raised = torch.relu(joints[:, :, FEET, 1] - floor - PLANTED_HEIGHT.to(vector)).sum(-1)
        return _frame_mean(raised, weight)

    return objective
