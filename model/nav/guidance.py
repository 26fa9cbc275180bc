"""The navigation's test-time objectives (paper §3.3): goal reaching J_g and floor collision J_c,
on root trajectories (B, N, 5) in metres (see `model.core.guidance` for how they are applied)."""

from __future__ import annotations

import torch

from model.core.config import FloorCropConfig
from model.core.guidance import Objective, last_frames
from model.nav.scene import pelvis_floor_depth


def nav_goal_objective(goal: torch.Tensor, lengths: torch.Tensor) -> Objective:
    """J_g of navigation: squared distance of the last frame's pelvis xz and heading (cos, sin)
    to the goal roots (B, 5)."""

    def objective(root: torch.Tensor) -> torch.Tensor:
        diff = last_frames(root, lengths)[:, [0, 2, 3, 4]] - goal[:, [0, 2, 3, 4]].to(root)
        return (diff ** 2).sum(-1)

    return objective


def floor_collision_objective(distance: torch.Tensor, valid: torch.Tensor, crop: FloorCropConfig) -> Objective:
    """J_c: per sample, the mean over valid frames of the pelvis's distance off the walkable
    floor, from the crops' `outside_distance` maps (B, 1, S, S)."""
    weight = valid.to(torch.float32)

    def objective(root: torch.Tensor) -> torch.Tensor:
        depth = pelvis_floor_depth(distance.to(root), root, crop)
        return (depth * weight.to(root)).sum(-1) / weight.sum(-1).clamp(min=1.0).to(root)

    return objective
