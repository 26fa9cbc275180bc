"""Fit chairs to seated body-proxy points by contact and penetration losses (MOVER-style).

The chair vertex transform is ``v' = R_y(yaw) diag(s, s*h, s) v + (tx, 0, tz)``: the chair stays
on the floor, `s` (uniform scale) in [0.6, 1.4] and `h` (height scale) in [0.5, 1.0]. A coarse
grid search over (yaw, s, h, tx, tz) seeds Adam, batched over chairs and candidates.

Signed distance under non-uniform scale uses a locally planar approximation: a model-space
distance `d` with unit gradient `n` becomes `d / |S^-1 n|` in the world (exact for planes, which
is what chairs are mostly made of), clamped to [min scale, max scale] times `d`, the bounds that
hold for any shape; inside a part, where the gradient fades on the medial ridge, it blends
towards the max scale so that penetration is not underestimated. `sampaug.verify` checks
accepted fits against the exact transformed mesh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from motion.geometry import rigid_transform
from motion.seeding import item_rng
from sampaug.sdf import ChairSDF, GridSDFBatch

YAW, TX, TZ, SCALE, HEIGHT = range(5)


@dataclass(frozen=True)
class FitConfig:
    """Search grid, optimiser, loss weights and acceptance thresholds (metres, degrees)."""

    buttocks_region: str = "buttocks"
    thighs_region: str = "thighs"
    back_region: str = "back"
    lean_angle_deg: float = 10.0  # torso tilted back by more than this: the back must touch
    seat_band: float = 0.03  # seat contacts: buttocks/thigh points this close to the lowest
    back_band: float = 0.03  # back contacts: back points this close to the rearmost
    yaw_span_deg: float = 40.0  # yaw grid around the body's facing direction
    yaw_steps: int = 5
    full_circle_yaw_steps: int = 12  # when the facing direction is unknown
    scale_steps: int = 5
    height_steps: int = 4
    forward_steps: int = 5
    forward_span: float = 0.3
    lateral_steps: int = 3
    lateral_span: float = 0.1
    search_frames: int = 4
    search_points: int = 48  # proxy points per frame in the search (half contacts where possible)
    search_chunk_points: int = 1_000_000
    top_k: int = 3
    optimise_frames: int = 12
    optimise_points: int = 256
    iterations: int = 30
    lr: float = 0.01
    final_lr_fraction: float = 0.05  # cosine decay of the learning rate down to this fraction
    contact_rho: float = 0.05
    contact_weight: float = 1.0
    back_weight: float = 1.0
    underside_weight: float = 0.1
    penetration_weight: float = 1.0
    depth_weight: float = 1.0  # per frame, the deepest point past depth_margin (the acceptance test)
    depth_margin: float = 0.02
    prior_weight: float = 0.01
    facing_prior: float = 5.0  # relative to the scale priors, inside prior_weight
    scale_range: tuple[float, float] = (0.6, 1.4)
    height_range: tuple[float, float] = (0.5, 1.0)
    max_contact_distance: float = 0.02
    penetration_depth: float = 0.03
    max_penetrating_fraction: float = 0.05


@dataclass(frozen=True)
class FitParams:
    """The chair transform's parameters (radians, metres, unitless scales)."""

    yaw: float
    tx: float
    tz: float
    scale: float
    height_scale: float

    def object_to_world(self) -> np.ndarray:
        """(4, 4) float64 matrix taking raw_model.obj vertices (column vectors) to the world."""
        matrix = rigid_transform(self.yaw, (self.tx, 0.0, self.tz))
        matrix[:3, :3] *= (self.scale, self.scale * self.height_scale, self.scale)
        return matrix


@dataclass(frozen=True)
class FitResult:
    """The best fit of one chair; `reason` says why it was accepted or rejected."""

    model_id: str
    params: FitParams
    object_to_world: np.ndarray
    losses: dict[str, float]
    accepted: bool
    reason: str


@dataclass(frozen=True)
class _Targets:
    """Seated points and per-point contact weights for the loss, as tensors."""

    points: torch.Tensor  # (F, P, 3)
    seat: torch.Tensor  # (F, P) 1 where the point must touch the seat
    back: torch.Tensor  # (F, P) 1 where the point must touch the back (leaning frames)
    facing_yaw: float | None  # yaw that turns the chair front (+Z) to the body's facing

    def subset(self, frames: np.ndarray, points: np.ndarray) -> _Targets:
        grid = np.ix_(frames, points)
        return _Targets(self.points[grid], self.seat[grid], self.back[grid], self.facing_yaw)


def body_forward(points: np.ndarray, masks: dict[str, np.ndarray], config: FitConfig) -> np.ndarray | None:
    """Per-frame horizontal unit facing direction (F, 3): buttocks towards thighs; None if unknown."""
    if config.buttocks_region not in masks or config.thighs_region not in masks:
        return None
    buttocks, thighs = masks[config.buttocks_region], masks[config.thighs_region]
    if not buttocks.any() or not thighs.any():
        return None
    direction = points[:, thighs].mean(axis=1) - points[:, buttocks].mean(axis=1)
    direction[:, 1] = 0.0
    norm = np.linalg.norm(direction, axis=1, keepdims=True)
    if (norm < 1e-3).any():
        return None
    return direction / norm


def _spine(back_points: np.ndarray) -> np.ndarray:
    """(F, 3) from the mean of the lower half of the back points to the mean of the upper half."""
    heights = back_points[..., 1]
    upper = heights >= np.median(heights, axis=1, keepdims=True)
    mean_upper = (back_points * upper[..., None]).sum(1) / np.maximum(upper.sum(1), 1)[:, None]
    mean_lower = (back_points * ~upper[..., None]).sum(1) / np.maximum((~upper).sum(1), 1)[:, None]
    return mean_upper - mean_lower


def leaning_frames(points: np.ndarray, masks: dict[str, np.ndarray], config: FitConfig) -> np.ndarray:
    """(F,) bool: frames whose back points tilt backwards more than `lean_angle_deg`."""
    back = masks.get(config.back_region)
    forward = body_forward(points, masks, config)
    if back is None or back.sum() < 2 or forward is None:
        return np.zeros(len(points), dtype=bool)
    spine = _spine(points[:, back])
    tilt = np.degrees(np.arctan2(-(spine * forward).sum(-1), spine[:, 1]))
    return tilt > config.lean_angle_deg


def contact_weights(points: np.ndarray, masks: dict[str, np.ndarray], leaning: np.ndarray,
                    config: FitConfig) -> tuple[np.ndarray, np.ndarray]:
    """(F, P) float masks of the points that must touch the seat and the back.

    Seat: the buttocks and thigh points within `seat_band` of the frame's lowest buttocks point
    (a body region is a whole surface; only its underside faces the seat, and on a high seat the
    thighs slope down past its front edge, so the lowest thigh points are not on it). Back, in
    leaning frames only:
    the back points within `back_band` of the rearmost one along the back's normal.
    """
    num_frames, num_points = points.shape[:2]
    none = np.zeros(num_points, dtype=bool)
    seat_region = masks.get(config.buttocks_region, none) | masks.get(config.thighs_region, none)
    buttocks = masks.get(config.buttocks_region, none)
    reference = np.where(buttocks if buttocks.any() else seat_region, points[..., 1], np.inf).min(axis=1)
    heights = points[..., 1]
    seat = seat_region & (np.abs(heights - reference[:, None]) <= config.seat_band)
    back = np.zeros((num_frames, num_points), dtype=bool)
    back_region = masks.get(config.back_region, none)
    forward = body_forward(points, masks, config)
    if leaning.any() and back_region.sum() >= 2 and forward is not None:
        spine = _spine(points[:, back_region])
        spine /= np.maximum(np.linalg.norm(spine, axis=1, keepdims=True), 1e-9)
        normal = -forward - (-forward * spine).sum(1, keepdims=True) * spine
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9)
        depth = np.where(back_region, np.einsum("fpd,fd->fp", points, normal), -np.inf)
        back = leaning[:, None] & back_region & (depth >= depth.max(axis=1, keepdims=True) - config.back_band)
    return seat.astype(np.float64), back.astype(np.float64)


def _to_model(params: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """World points (..., N, 3) into each candidate's (..., 5) chair model space."""
    yaw = params[..., YAW, None]
    c, s = torch.cos(yaw), torch.sin(yaw)
    dx = points[..., 0] - params[..., TX, None]
    dz = points[..., 2] - params[..., TZ, None]
    scale, height = params[..., SCALE, None], params[..., HEIGHT, None]
    return torch.stack(
        [(c * dx - s * dz) / scale, points[..., 1] / (scale * height), (s * dx + c * dz) / scale], dim=-1
    )


def _norm3(v: torch.Tensor) -> torch.Tensor:
    # torch.linalg.vector_norm is very slow on CPU for large (..., 3) tensors.
    return torch.sqrt((v * v).sum(-1))


def _world_sdf(batch: GridSDFBatch, params: torch.Tensor, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Approximate world signed distance (C, K, N) at points (N, 3) for candidates (C, K, 5), and
    the y component of the chair's unit outward normal there (yaw and positive scales keep its sign)."""
    num_chairs, num_candidates = params.shape[:2]
    model = _to_model(params, points.expand(num_chairs, num_candidates, -1, -1))
    distance, gradient = batch.sample(model.reshape(num_chairs, -1, 3))
    distance = distance.reshape(num_chairs, num_candidates, -1)
    gradient = gradient.reshape(num_chairs, num_candidates, -1, 3)
    gradient_norm = _norm3(gradient)
    normal = gradient / gradient_norm.clamp_min(1e-6)[..., None]
    scale, height = params[..., SCALE, None], params[..., HEIGHT, None]
    inv_scale = torch.stack([1.0 / scale, 1.0 / (scale * height), 1.0 / scale], dim=-1)
    factor = 1.0 / _norm3(normal * inv_scale).clamp_min(1e-6)
    factor = torch.minimum(torch.maximum(factor, scale * height), scale)
    # On the medial ridge inside a part the gradient's direction is meaningless (its norm drops
    # well below 1): there use the largest scale, so penetration depth is not underestimated.
    reliable = gradient_norm.clamp(0.0, 1.0) ** 2
    factor = torch.where(distance < 0, reliable * factor + (1.0 - reliable) * scale, factor)
    return distance * factor, normal[..., 1]


def _robust_distance(x: torch.Tensor, rho: float) -> torch.Tensor:
    """|x| near 0, saturating at `rho`: far points (a thigh past the seat edge) cannot dominate.

    Linear rather than Geman-McClure's quadratic near 0, so the contact pull does not vanish
    against the penetration term's constant push and Adam settles within millimetres.
    """
    magnitude = x.abs()
    return rho * magnitude / (magnitude + rho)


def _weighted_mean(values: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    return (values * weights).sum((-2, -1)) / weights.sum().clamp_min(1.0)


def _losses(batch: GridSDFBatch, params: torch.Tensor, targets: _Targets, config: FitConfig) -> dict[str, torch.Tensor]:
    """Loss terms (C, K) of candidates `params` (C, K, 5)."""
    num_frames, num_points = targets.points.shape[:2]
    sdf, normal_y = _world_sdf(batch, params, targets.points.reshape(-1, 3))
    sdf = sdf.reshape(*params.shape[:2], num_frames, num_points)
    normal_y = normal_y.reshape(sdf.shape)
    contact = _weighted_mean(_robust_distance(sdf, config.contact_rho), targets.seat)
    # Seat contacts must touch a surface facing up: otherwise a thin seat can be "touched" from
    # below with the slab hidden inside the body, where no surface point sees it.
    underside = _weighted_mean(torch.relu(-normal_y), targets.seat)
    back = _weighted_mean(_robust_distance(sdf, config.contact_rho), targets.back)
    penetration = torch.relu(-sdf).mean((-2, -1))
    # The mean above barely sees one calf point pushed into a seat front in every frame, which
    # is exactly what acceptance rejects: penalise each frame's deepest point too.
    deep = torch.relu(torch.relu(-sdf).amax(dim=-1) - config.depth_margin).mean(-1)
    prior = (params[..., SCALE] - 1.0) ** 2 + (params[..., HEIGHT] - 1.0) ** 2
    if targets.facing_yaw is not None:
        # People face the front of what they sit on; without this a chair without arms may turn
        # by ten degrees or so at no cost in contact.
        prior = prior + config.facing_prior * (1.0 - torch.cos(params[..., YAW] - targets.facing_yaw))
    total = (config.contact_weight * contact + config.back_weight * back
             + config.underside_weight * underside
             + config.penetration_weight * penetration + config.depth_weight * deep
             + config.prior_weight * prior)
    return {"total": total, "contact": contact, "back_contact": back, "underside": underside,
            "penetration": penetration, "deep_penetration": deep, "prior": prior, "sdf": sdf}


def _search_grid(targets: _Targets, config: FitConfig) -> torch.Tensor:
    """Candidate parameters (G, 5) around the seat contacts."""
    seat_points = targets.points[targets.seat > 0].numpy()
    anchor = seat_points.mean(axis=0)
    if targets.facing_yaw is None:
        yaws = np.linspace(0.0, 2 * np.pi, config.full_circle_yaw_steps, endpoint=False)
        ahead = np.array([0.0, 0.0, 1.0])
    else:
        ahead = np.array([np.sin(targets.facing_yaw), 0.0, np.cos(targets.facing_yaw)])
        span = np.radians(config.yaw_span_deg)
        yaws = targets.facing_yaw + np.linspace(-span, span, config.yaw_steps)
    side = np.array([ahead[2], 0.0, -ahead[0]])
    axes = np.meshgrid(
        yaws,
        np.linspace(*config.scale_range, config.scale_steps),
        np.linspace(*config.height_range, config.height_steps),
        np.linspace(-config.forward_span, config.forward_span, config.forward_steps),
        np.linspace(-config.lateral_span, config.lateral_span, config.lateral_steps),
        indexing="ij",
    )
    yaw, scale, height, along, across = (a.ravel() for a in axes)
    position = anchor + along[:, None] * ahead + across[:, None] * side
    grid = np.stack([yaw, position[:, 0], position[:, 2], scale, height], axis=1)
    return torch.as_tensor(grid, dtype=targets.points.dtype)


@torch.no_grad()
def _search(batch: GridSDFBatch, grid: torch.Tensor, targets: _Targets, config: FitConfig) -> torch.Tensor:
    """The `top_k` grid candidates (C, K, 5) of each chair by total loss."""
    num_chairs, points = len(batch.model_ids), targets.points.shape[0] * targets.points.shape[1]
    chunk = max(1, config.search_chunk_points // (points * num_chairs))
    totals = torch.cat([
        _losses(batch, grid[start:start + chunk].expand(num_chairs, -1, -1), targets, config)["total"]
        for start in range(0, len(grid), chunk)
    ], dim=1)
    best = torch.topk(totals, min(config.top_k, len(grid)), dim=1, largest=False, sorted=True).indices
    return grid[best]


def _optimise(batch: GridSDFBatch, start: torch.Tensor, targets: _Targets, config: FitConfig) -> torch.Tensor:
    """Adam from candidates `start` (C, K, 5); each candidate's gradient is its own loss's."""
    params = start.clone().requires_grad_(True)
    optimiser = torch.optim.Adam([params], lr=config.lr)
    floor = config.final_lr_fraction
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimiser, lambda i: floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * i / config.iterations)))
    low = torch.tensor([-torch.inf, -torch.inf, -torch.inf, config.scale_range[0], config.height_range[0]])
    high = torch.tensor([torch.inf, torch.inf, torch.inf, config.scale_range[1], config.height_range[1]])
    for _ in range(config.iterations):
        optimiser.zero_grad()
        _losses(batch, params, targets, config)["total"].sum().backward()
        optimiser.step()
        schedule.step()
        with torch.no_grad():
            params.copy_(torch.maximum(torch.minimum(params, high.to(params.dtype)), low.to(params.dtype)))
    return params.detach()


@torch.no_grad()
def _result(batch: GridSDFBatch, chair: int, params: torch.Tensor, targets: _Targets,
            config: FitConfig) -> FitResult:
    """Evaluate one chair's final candidate (5,) on all seated frames and decide acceptance."""
    one = batch.subset([chair])
    terms = _losses(one, params[None, None], targets, config)
    sdf = terms.pop("sdf")[0, 0]
    contact_mask = (targets.seat + targets.back) > 0
    mean_contact = float(sdf.abs()[contact_mask].mean())
    depth = (-sdf).amax(dim=1)
    fraction = float((depth > config.penetration_depth).double().mean())
    losses = {name: float(value[0, 0]) for name, value in terms.items()}
    losses.update(mean_contact_distance=mean_contact, penetrating_frame_fraction=fraction,
                  max_depth=float(depth.max().clamp_min(0.0)))
    fit = FitParams(*(float(v) for v in params))
    if mean_contact > config.max_contact_distance:
        accepted, reason = False, (f"mean contact distance {mean_contact:.3f} m > "
                                   f"{config.max_contact_distance:.3f} m")
    elif fraction > config.max_penetrating_fraction:
        accepted, reason = False, (f"{fraction:.1%} of seated frames penetrate deeper than "
                                   f"{config.penetration_depth:.3f} m (> {config.max_penetrating_fraction:.0%})")
    else:
        accepted, reason = True, "accepted"
    return FitResult(batch.model_ids[chair], fit, fit.object_to_world(), losses, accepted, reason)


def _prepare(seated_points: np.ndarray, contact_masks: dict[str, np.ndarray], config: FitConfig,
             seed: int, leaning: np.ndarray | None) -> tuple[_Targets, _Targets, _Targets]:
    """Validate inputs; targets for all frames, the optimisation subset and the search subset."""
    points = np.asarray(seated_points, dtype=np.float64)
    if points.ndim != 3 or points.shape[-1] != 3 or len(points) == 0:
        raise ValueError(f"seated_points must have shape (F>0, P, 3), got {points.shape}")
    if not np.isfinite(points).all():
        raise ValueError("seated_points contain non-finite values")
    masks = {name: np.asarray(mask, dtype=bool) for name, mask in contact_masks.items()}
    for name, mask in masks.items():
        if mask.shape != (points.shape[1],):
            raise ValueError(f"contact mask {name!r} has shape {mask.shape}, expected ({points.shape[1]},)")
    leaning = leaning_frames(points, masks, config) if leaning is None else np.asarray(leaning, dtype=bool)
    seat, back = contact_weights(points, masks, leaning, config)
    if not seat.any():
        raise ValueError(f"no seat contact points: regions {config.buttocks_region!r} and "
                         f"{config.thighs_region!r} are empty or missing")
    rng = item_rng(seed, "chair-fit-subsets")
    chosen = np.sort(rng.choice(len(points), min(config.optimise_frames, len(points)), replace=False))
    forward = body_forward(points[chosen], masks, config)
    facing = None if forward is None else float(np.arctan2(*forward.sum(axis=0)[[0, 2]]))
    everything = _Targets(*(torch.as_tensor(a, dtype=torch.float32) for a in (points, seat, back)), facing)
    search = chosen[np.linspace(0, len(chosen) - 1, min(config.search_frames, len(chosen))).astype(int)]
    contact = (seat + back).any(axis=0)
    optimise_targets = everything.subset(chosen, _point_subset(contact, config.optimise_points, rng))
    search_targets = everything.subset(search, _point_subset(contact, config.search_points, rng))
    return everything, optimise_targets, search_targets


def _point_subset(contact: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Sorted indices of at most `count` points, half of them contacts where there are enough."""
    if count >= len(contact):
        return np.arange(len(contact))
    contacts, others = np.flatnonzero(contact), np.flatnonzero(~contact)
    num_contacts = min(len(contacts), max(count // 2, count - len(others)))
    picked = [rng.choice(contacts, num_contacts, replace=False),
              rng.choice(others, count - num_contacts, replace=False)]
    return np.sort(np.concatenate(picked))


def fit_chairs(seated_points: np.ndarray, contact_masks: dict[str, np.ndarray], chairs: list[ChairSDF],
               config: FitConfig = FitConfig(), seed: int = 0,
               leaning: np.ndarray | None = None) -> list[FitResult]:
    """Fit every chair to the seated frames, batched over chairs and candidates.

    Args:
        seated_points: (F, P, 3) body-proxy points of the seated frames, world frame.
        contact_masks: region name -> (P,) bool, e.g. from `BodyProxy.region_mask`.
        chairs: grids of one resolution.
        config: search, optimiser and acceptance settings.
        seed: seeds the choice of frames used for search and optimisation.
        leaning: (F,) bool frames that must touch the back; default `leaning_frames`.

    Returns:
        One `FitResult` per chair, in order.
    """
    everything, optimise, search = _prepare(seated_points, contact_masks, config, seed, leaning)
    if not chairs:
        return []
    batch = GridSDFBatch.from_chairs(chairs)
    start = _search(batch, _search_grid(search, config), search, config)
    final = _optimise(batch, start, optimise, config)
    best = _losses(batch, final, optimise, config)["total"].argmin(dim=1)
    return [_result(batch, c, final[c, best[c]], everything, config) for c in range(len(chairs))]


def fit_chairs_unbatched(seated_points: np.ndarray, contact_masks: dict[str, np.ndarray],
                         chairs: list[ChairSDF], config: FitConfig = FitConfig(), seed: int = 0,
                         leaning: np.ndarray | None = None) -> list[FitResult]:
    """`fit_chairs` one chair and one candidate at a time: the reference and benchmark baseline."""
    everything, optimise, search = _prepare(seated_points, contact_masks, config, seed, leaning)
    grid = _search_grid(search, config)
    results = []
    for chair in chairs:
        batch = GridSDFBatch.from_chairs([chair])
        start = _search(batch, grid, search, config)[0]
        finals = [_optimise(batch, candidate[None, None], optimise, config)[0, 0] for candidate in start]
        totals = [float(_losses(batch, f[None, None], optimise, config)["total"]) for f in finals]
        results.append(_result(batch, 0, finals[int(np.argmin(totals))], everything, config))
    return results
