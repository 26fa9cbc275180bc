"""Floor-map crops in the canonical motion frame, resampled from a room's walkable map.

Room maps: rows follow +z, columns follow +x, cell (0, 0)'s corner at world (origin_x, origin_z).
Crops use the same layout in the canonical frame, centred on `FloorCropConfig.center_x/z`, so a
canonical (x, z) maps to crop coordinates by `canonical_to_grid`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from scipy import ndimage

from model.core.config import FloorCropConfig


@dataclass(frozen=True)
class RoomMap:
    """A room's walkable map (H, W) in {0, 1} and its placement on the world xz plane."""

    walkable: torch.Tensor
    resolution: float
    origin_x: float
    origin_z: float

    @property
    def size_xz(self) -> tuple[float, float]:
        """World extent (metres) along x and z."""
        height, width = self.walkable.shape
        return width * self.resolution, height * self.resolution


def canonical_to_grid(xz: torch.Tensor, cfg: FloorCropConfig) -> torch.Tensor:
    """Canonical (..., 2) metres -> grid_sample coordinates (align_corners=False) of the crop."""
    center = xz.new_tensor([cfg.center_x, cfg.center_z])
    return (xz - center) / cfg.extent


def crop_pixel_centres(cfg: FloorCropConfig) -> torch.Tensor:
    """Canonical xz (metres) of every crop pixel centre, shape (size, size, 2), [row, col]."""
    offsets = (torch.arange(cfg.size, dtype=torch.float64) + 0.5) * cfg.resolution - cfg.extent
    z, x = torch.meshgrid(offsets + cfg.center_z, offsets + cfg.center_x, indexing="ij")
    return torch.stack([x, z], dim=-1)


def crop_floor_map(room: RoomMap, canonical_to_world: np.ndarray, cfg: FloorCropConfig) -> torch.Tensor:
    """The (size, size) float32 walkable crop of `room` seen from the canonical motion frame.

    Outside the room counts as not walkable.
    """
    matrix = torch.as_tensor(np.asarray(canonical_to_world, dtype=np.float64).reshape(4, 4))
    xz = crop_pixel_centres(cfg)
    # Canonical points lie on the floor (y = 0); only the xz rows/columns of the matrix matter.
    world_x = matrix[0, 0] * xz[..., 0] + matrix[0, 2] * xz[..., 1] + matrix[0, 3]
    world_z = matrix[2, 0] * xz[..., 0] + matrix[2, 2] * xz[..., 1] + matrix[2, 3]
    width_m, height_m = room.size_xz
    grid = torch.stack(
        [2.0 * (world_x - room.origin_x) / width_m - 1.0, 2.0 * (world_z - room.origin_z) / height_m - 1.0],
        dim=-1,
    )
    crop = F.grid_sample(
        room.walkable.to(torch.float32)[None, None],
        grid[None].to(torch.float32),
        mode=cfg.interpolation,
        padding_mode="zeros",
        align_corners=False,
    )
    return crop[0, 0]


def outside_distance(walkable: torch.Tensor, resolution: float, clearance: float = 0.0) -> torch.Tensor:
    """(size, size) float32 metres by which each pixel of a walkable crop (values in [0, 1],
    walkable where >= 0.5) falls short of `clearance` from the walkable region's edge: with
    clearance 0, 0 on walkable pixels and the distance to the edge off them (the paper's 2D
    distance map of the floor); with a clearance, walkable pixels nearer the edge than it cost
    what they lack, and blocked ones the clearance more, so that J_c keeps the pelvis that far
    from furniture and walls. Raises if nothing in the crop is walkable."""
    blocked = walkable.detach().cpu().numpy() < 0.5
    if blocked.all():
        raise ValueError("floor-map crop has no walkable pixel")
    if clearance < 0:
        raise ValueError(f"clearance must be >= 0, got {clearance}")
    # A pixel centre lies half a pixel beyond the edge it shares with its nearest pixel of the other kind.
    outside = (ndimage.distance_transform_edt(blocked) - 0.5) * resolution
    distance = np.where(blocked, outside + clearance, 0.0)
    if clearance > 0 and blocked.any():
        inside = (ndimage.distance_transform_edt(~blocked) - 0.5) * resolution
        distance = np.where(blocked, distance, np.maximum(clearance - inside, 0.0))
    return torch.from_numpy(distance.astype(np.float32))


def sample_grid(grid: torch.Tensor, xz: torch.Tensor, cfg: FloorCropConfig) -> torch.Tensor:
    """Bilinear values (B, N, C) of a crop-aligned grid (B, C, h, w) at canonical xz (B, N, 2)
    metres; points beyond the crop take the border's value."""
    sampled = F.grid_sample(grid, canonical_to_grid(xz, cfg)[:, None], mode="bilinear",
                            padding_mode="border", align_corners=False)
    return sampled[:, :, 0].transpose(1, 2)
