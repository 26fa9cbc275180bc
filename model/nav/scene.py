"""Scene branches: a floor-map encoder queried at each frame's noisy pelvis, fed either to a
ControlNet-style trainable copy of the base (OmniControl) or to one network (TRACE-style).

Extra condition keys: `floor_map` (B, 1, S, S) walkable crop in the canonical frame; `map_features`
(B, C, h, w), filled once by `prepare` so sampling does not re-encode the map at every step.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from model.core.config import FloorCropConfig, SceneConfig
from model.core.control import ControlBranch
from model.core.denoiser import MotionDenoiser, impose
from model.nav.floormap import sample_grid
from model.nav.resnet import ResNet18

_STAGE_STRIDES = (4, 8, 16, 32)


class FloorMapEncoder(nn.Module):
    """ResNet-18 trunk plus a top-down upsampling decoder (FPN-like) to a feature grid at
    1/stride of the input resolution."""

    def __init__(self, cfg: SceneConfig) -> None:
        super().__init__()
        if cfg.map_stride not in _STAGE_STRIDES:
            raise ValueError(f"map_stride must be one of {_STAGE_STRIDES}, got {cfg.map_stride}")
        self.trunk = ResNet18(1, cfg.map_encoder_width)
        self.used = _STAGE_STRIDES.index(cfg.map_stride)
        width = self.trunk.channels[0]
        self.lateral = nn.ModuleList(nn.Conv2d(c, width, 1) for c in self.trunk.channels[self.used:])
        self.out = nn.Sequential(nn.Conv2d(width, width, 3, 1, 1), nn.ReLU(inplace=True),
                                 nn.Conv2d(width, cfg.map_channels, 3, 1, 1))

    def forward(self, floor_map: torch.Tensor) -> torch.Tensor:
        stages = self.trunk(floor_map)[self.used:]
        x = self.lateral[-1](stages[-1])
        for lateral, stage in zip(reversed(self.lateral[:-1]), reversed(stages[:-1])):
            x = F.interpolate(x, size=stage.shape[-2:], mode="bilinear", align_corners=False) + lateral(stage)
        return self.out(x)


def pelvis_floor_depth(distance: torch.Tensor, root: torch.Tensor, floor_map: FloorCropConfig) -> torch.Tensor:
    """(B, N) how far (m) each pelvis of `root` (B, N, 5, canonical metres) lies off the walkable
    floor, read bilinearly from the crops' `outside_distance` maps (B, 1, S, S); differentiable
    in the pelvis xz."""
    return sample_grid(distance, root[..., [0, 2]], floor_map)[..., 0]


def floor_penetration(distance: torch.Tensor, root: torch.Tensor, valid: torch.Tensor,
                      floor_map: FloorCropConfig) -> torch.Tensor:
    """Mean over the valid frames of the batch of `pelvis_floor_depth`: the paper's collision
    objective J_c (the trainer's penalty)."""
    depth = pelvis_floor_depth(distance, root, floor_map)
    weight = valid.to(depth.dtype)
    return (depth * weight).sum() / weight.sum().clamp(min=1.0)


class SceneModule(nn.Module):
    """Map encoder and the per-frame pelvis query shared by the scene variants, each of which
    names the `MotionDenoiser` it runs as `denoiser`.

    Args:
        root_mean, root_std: root normalisation (5,), to put the noisy pelvis back in metres.
    """

    def __init__(self, scene: SceneConfig, floor_map: FloorCropConfig,
                 root_mean: torch.Tensor, root_std: torch.Tensor) -> None:
        super().__init__()
        self.floor_map_cfg = floor_map
        self.map_encoder = FloorMapEncoder(scene)
        self.register_buffer("root_mean", torch.as_tensor(root_mean, dtype=torch.float32).clone())
        self.register_buffer("root_std", torch.as_tensor(root_std, dtype=torch.float32).clone())

    def prepare(self, cond: dict) -> dict:
        """Encode the floor map once (sampling; training encodes it at every call), and the
        denoiser's own (`MotionDenoiser.prepare`)."""
        return {**self.denoiser.prepare(cond), "map_features": self.map_encoder(cond["floor_map"])}

    def pelvis_features(self, xt: torch.Tensor, cond: dict) -> torch.Tensor:
        """Map features (B, N, C) at each frame's imposed noisy pelvis (x, z)."""
        grid = cond["map_features"] if "map_features" in cond else self.map_encoder(cond["floor_map"])
        xz = impose(xt, cond)[..., [0, 2]] * self.root_std[[0, 2]] + self.root_mean[[0, 2]]
        return sample_grid(grid, xz, self.floor_map_cfg)


class ControlNetDenoiser(SceneModule):
    """Frozen base steered by a `ControlBranch` whose signal is the map features at each frame's
    noisy pelvis (OmniControl)."""

    def __init__(self, base: MotionDenoiser, scene: SceneConfig, floor_map: FloorCropConfig,
                 root_mean: torch.Tensor, root_std: torch.Tensor) -> None:
        super().__init__(scene, floor_map, root_mean, root_std)
        self.base = base
        self.control = ControlBranch(base, scene.map_channels)

    def forward(self, xt: torch.Tensor, t: torch.Tensor, cond: dict) -> torch.Tensor:
        residuals = self.control.residuals(xt, t, cond, self.pelvis_features(xt, cond))
        return self.base(xt, t, cond, residuals=residuals)

    @property
    def denoiser(self) -> MotionDenoiser:
        return self.base


class SingleSceneDenoiser(SceneModule):
    """One denoiser whose frame inputs are `[x~_t ; m ; f_t]` (TRACE-style), trained from scratch."""

    def __init__(self, net: MotionDenoiser, scene: SceneConfig, floor_map: FloorCropConfig,
                 root_mean: torch.Tensor, root_std: torch.Tensor) -> None:
        super().__init__(scene, floor_map, root_mean, root_std)
        self.net = net

    def forward(self, xt: torch.Tensor, t: torch.Tensor, cond: dict) -> torch.Tensor:
        return self.net(xt, t, cond, extra=self.pelvis_features(xt, cond))

    @property
    def denoiser(self) -> MotionDenoiser:
        return self.net
