"""Independent check of a chair fit against the exact transformed mesh (not the fitting grid).

Exact open3d signed distance of the transformed chair at the seated proxy points gives the mean
contact distance and the penetrating frames; a ray cast straight down from the pelvis must hit
the chair a few centimetres below the buttocks at most (a seat is there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
import trimesh

from sampaug.fitting import FitConfig, contact_weights, leaning_frames
from sampaug.sdf import exact_signed_distance, raycasting_scene


@dataclass(frozen=True)
class VerifyConfig:
    """Acceptance thresholds (metres) of the independent check."""

    max_contact_distance: float = 0.02
    penetration_depth: float = 0.03
    max_penetrating_fraction: float = 0.05
    max_seat_gap: float = 0.05  # seat at most this far below the buttocks' lowest point
    max_seat_overlap: float = 0.03  # ... and at most this far above it
    min_seat_hit_fraction: float = 0.95


@dataclass(frozen=True)
class VerifyReport:
    """Measured quantities of one fit and whether they pass."""

    mean_contact_distance: float
    penetrating_frame_fraction: float
    max_depth: float
    seat_hit_fraction: float
    ok: bool
    reason: str


def seat_gaps(mesh: trimesh.Trimesh, pelvis: np.ndarray, buttocks_bottom: np.ndarray) -> np.ndarray:
    """Per frame, the buttocks' lowest height minus the height of the first chair hit straight
    below the pelvis; +inf where the ray misses the chair."""
    origins = np.asarray(pelvis, dtype=np.float32)
    directions = np.tile(np.array([0.0, -1.0, 0.0], dtype=np.float32), (len(origins), 1))
    rays = o3d.core.Tensor(np.concatenate([origins, directions], axis=1))
    hit_distance = raycasting_scene(mesh).cast_rays(rays)["t_hit"].numpy().astype(np.float64)
    return np.asarray(buttocks_bottom, dtype=np.float64) - (origins[:, 1] - hit_distance)


def verify_fit(mesh: trimesh.Trimesh, object_to_world: np.ndarray, seated_points: np.ndarray,
               contact_masks: dict[str, np.ndarray], pelvis: np.ndarray,
               config: VerifyConfig = VerifyConfig(), fit_config: FitConfig = FitConfig(),
               leaning: np.ndarray | None = None) -> VerifyReport:
    """Check a fit: `mesh` in model space placed by `object_to_world`, against the seated frames.

    Args:
        mesh: the watertight chair (raw_model.obj space).
        object_to_world: (4, 4) transform from the fit.
        seated_points: (F, P, 3) proxy points, world frame.
        contact_masks: region name -> (P,) bool, as given to the fit.
        pelvis: (F, 3) pelvis positions (the ray origins).
        config: thresholds of this check.
        fit_config: region names and the leaning rule, as used by the fit.
        leaning: (F,) frames that must touch the back; default `leaning_frames`.
    """
    points = np.asarray(seated_points, dtype=np.float64)
    masks = {name: np.asarray(mask, dtype=bool) for name, mask in contact_masks.items()}
    placed = mesh.copy().apply_transform(object_to_world)
    sdf = exact_signed_distance(placed, points)
    leaning = leaning_frames(points, masks, fit_config) if leaning is None else np.asarray(leaning, bool)
    seat, back = contact_weights(points, masks, leaning, fit_config)
    mean_contact = float(np.abs(sdf[(seat + back) > 0]).mean())
    depth = -sdf.min(axis=1)
    fraction = float((depth > config.penetration_depth).mean())
    buttocks_bottom = points[:, masks[fit_config.buttocks_region]][..., 1].min(axis=1)
    gaps = seat_gaps(placed, pelvis, buttocks_bottom)
    hit_fraction = float(((gaps <= config.max_seat_gap) & (gaps >= -config.max_seat_overlap)).mean())
    failures = []
    if mean_contact > config.max_contact_distance:
        failures.append(f"mean contact distance {mean_contact:.3f} m > {config.max_contact_distance:.3f} m")
    if fraction > config.max_penetrating_fraction:
        failures.append(f"{fraction:.1%} of frames penetrate deeper than {config.penetration_depth:.3f} m")
    if hit_fraction < config.min_seat_hit_fraction:
        failures.append(f"seat found below the pelvis in only {hit_fraction:.1%} of frames")
    return VerifyReport(mean_contact, fraction, max(float(depth.max()), 0.0), hit_fraction,
                        not failures, "; ".join(failures) or "ok")
