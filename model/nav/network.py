"""The navigation root-trajectory model (paper §3.3, Fig. 3a): conditions and model assembly."""

from __future__ import annotations

import torch
from torch import nn

from model.core.config import RunConfig
from model.core.denoiser import build_denoiser
from model.nav.scene import ControlNetDenoiser, SingleSceneDenoiser


def start_goal_known(start: torch.Tensor, goal: torch.Tensor, length: torch.Tensor,
                     num_frames: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Known values and mask (B, N, D): start at frame 0, goal at each sequence's last valid frame."""
    batch, dim = start.shape
    known = torch.zeros(batch, num_frames, dim, dtype=start.dtype, device=start.device)
    mask = torch.zeros_like(known)
    rows = torch.arange(batch, device=start.device)
    last = (length - 1).to(start.device)
    known[:, 0], known[rows, last] = start, goal
    mask[:, 0], mask[rows, last] = 1.0, 1.0
    return known, mask


def nav_condition(batch: dict, text: torch.Tensor) -> dict:
    """Condition dict for a collated batch (see `model.nav.data.collate`) and its text embeddings."""
    known, mask = start_goal_known(batch["start"], batch["goal"], batch["length"], batch["valid"].shape[1])
    cond = {"text": text, "known": known, "known_mask": mask, "valid": batch["valid"]}
    if "floor_map" in batch:
        cond["floor_map"] = batch["floor_map"]
    return cond


def build_nav_model(cfg: RunConfig, root_mean: torch.Tensor, root_std: torch.Tensor,
                    base_state: dict | None = None) -> nn.Module:
    """The denoiser for `cfg.stage` and `cfg.scene.branch`.

    nav-base is always the base alone. nav-scene: "controlnet" wraps a base (weights
    `base_state`, copied into the branch) that is frozen unless `one_stage`; "single" is one
    network with map features in its frame inputs; "none" is the base.
    """
    branch = cfg.scene.branch if cfg.stage == "nav-scene" else "none"
    if branch == "none":
        return build_denoiser(cfg)
    if branch == "controlnet":
        base = build_denoiser(cfg)
        if base_state is not None:
            base.load_state_dict(base_state)
        base.requires_grad_(cfg.scene.one_stage)
        return ControlNetDenoiser(base, cfg.scene, cfg.floor_crop, root_mean, root_std)
    if branch == "single":
        net = build_denoiser(cfg, extra_frame_dim=cfg.scene.map_channels)
        return SingleSceneDenoiser(net, cfg.scene, cfg.floor_crop, root_mean, root_std)
    raise ValueError(f"unknown scene branch {branch!r} (expected none, controlnet or single)")


def uses_floor_map(cfg: RunConfig) -> bool:
    """Whether the model built for `cfg` reads floor-map crops."""
    return cfg.stage == "nav-scene" and cfg.scene.branch != "none"

