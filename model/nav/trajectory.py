"""One navigation trajectory from a start, a goal and a text, with the test-time controls:
guidance objectives (goal J_g, floor collision J_c) and trajectory blending (paper §3.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from model.core.checkpoint import TrainedModel
from model.core.diffusion import GaussianDiffusion, Sampler, X0Correction, classifier_free
from model.core.guidance import GuidanceTerm, x0_guidance
from model.core.seeds import generators
from model.core.text import TextEncoder
from model.nav.floormap import outside_distance
from model.nav.guidance import floor_collision_objective, nav_goal_objective
from model.nav.network import nav_condition, uses_floor_map


@dataclass
class NavGuidance:
    """Weights of the navigation guidance terms (0 switches a term off; paper §4.1: 30, 1000)
    and the clearance (m) that J_c keeps the pelvis from the walkable floor's edge (0: the
    paper's J_c, the distance off the floor; see `model.nav.floormap.outside_distance`)."""

    goal: float = 30.0
    collision: float = 1000.0
    clearance: float = 0.0


@dataclass
class NavRequest:
    """One trajectory to sample, canonical metres: start and goal roots (5,), its frame count,
    the room's walkable crop (S, S) in the canonical frame (scene models and J_c), and an
    optional path (num_frames, 2) of xz to blend towards with `blend` s (1: no blending), each
    frame towards the path's point of the same frame ("time", the paper's) or the path's point
    as far along it as the frame is along the model's own path ("pace"; see `path_blend`)."""

    sample_id: str
    text: str
    start: np.ndarray
    goal: np.ndarray
    num_frames: int
    floor_map: torch.Tensor | None = None
    path: np.ndarray | None = None
    blend: float = 1.0
    blend_to: str = "time"


def at_own_pace(points: torch.Tensor, path: torch.Tensor) -> torch.Tensor:
    """(B, N, 2) the points of `path` (B, N, 2, evenly spaced along its length, as
    `model.nav.paths.resample_path` gives) at the fractions of their own length that `points`
    (B, N, 2) have walked at each frame: the path walked at the pace of `points`."""
    walked = torch.cat([torch.zeros_like(points[:, :1, 0]),
                        torch.cumsum((points[:, 1:] - points[:, :-1]).norm(dim=-1), dim=1)], dim=1)
    position = walked / walked[:, -1:].clamp(min=1e-9) * (path.shape[1] - 1)
    low = position.floor().long().clamp(max=path.shape[1] - 2)
    weight = (position - low)[..., None]
    take = lambda index: torch.gather(path, 1, index[..., None].expand(-1, -1, 2))  # noqa: E731
    return (1.0 - weight) * take(low) + weight * take(low + 1)


def ease_in(root: np.ndarray, frames: int) -> np.ndarray:
    """A root trajectory (N, 5) `[x, y, z, cos θ, sin θ]` re-timed to start from rest: frame t of
    the first `frames` is the trajectory at time c t^2 / (2 frames) (speed rising from 0), the
    rest at c (t - frames / 2), with c = (N - 1) / (N - 1 - frames / 2) so that it still ends on
    its last frame (the speed continuous, the rest of the walk c times the model's). For a walk
    that continues a motion standing still (e.g. after standing up), where frame 1 at the
    model's walking speed is a jerk."""
    root = np.asarray(root, np.float64)
    count = len(root)
    if frames < 1 or count <= frames + 1:
        return root.astype(np.float32)
    t = np.arange(count, dtype=np.float64)
    pace = (count - 1) / (count - 1 - frames / 2)  # the rest a little faster, to end on time
    times = pace * np.where(t < frames, t ** 2 / (2 * frames), t - frames / 2)
    low = np.minimum(np.floor(times).astype(int), count - 2)
    weight = (times - low)[:, None]
    eased = (1.0 - weight) * root[low] + weight * root[low + 1]
    eased[:, 3:] /= np.linalg.norm(eased[:, 3:], axis=-1, keepdims=True).clip(min=1e-9)
    return eased.astype(np.float32)


def path_blend(path: torch.Tensor, s: float, mean: torch.Tensor, std: torch.Tensor, to: str = "time") -> X0Correction:
    """The sampler's blend hook p~ = s * p_hat + (1 - s) * p on the xz of the predicted x0 over the
    path's frames (`path` (B, n, 2) metres, evenly spaced), p the path's point of the same frame
    ("time": the paper's, which also imposes the path's even pace, so a model that starts slowly
    is pulled forward, and across a corner) or the path's point as far along it as p_hat is along
    its own ("pace": `at_own_pace`, the model keeps its speeding up and slowing down). The map to
    normalised units is affine per channel, so blending there equals blending in metres."""
    if to not in ("time", "pace"):
        raise ValueError(f"blend_to must be 'time' or 'pace', got {to!r}")
    target = (path - mean[[0, 2]]) / std[[0, 2]]

    def blend(x0: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        x0 = x0.clone()
        frames = target.shape[1]
        predicted = x0[:, :frames, [0, 2]]
        if to == "time":
            towards = target.to(x0)
        else:
            metres = predicted * std[[0, 2]].to(x0) + mean[[0, 2]].to(x0)
            towards = (at_own_pace(metres, path.to(x0)) - mean[[0, 2]].to(x0)) / std[[0, 2]].to(x0)
        x0[:, :frames, [0, 2]] = s * predicted + (1.0 - s) * towards
        return x0

    return blend


@torch.no_grad()
def sample_navigation(trained: TrainedModel, request: NavRequest, text_encoder: TextEncoder,
                      guidance: NavGuidance = NavGuidance(), sample_steps: int | None = None,
                      guidance_scale: float | None = None, seed: int = 0,
                      device: str = "cpu", sampler: Sampler = "ddpm") -> tuple[np.ndarray, np.ndarray]:
    """(root, predicted), each (num_frames, 5) canonical metres: the sample (start and goal
    imposed) and the model's own last x0 before the imposition (`sampler`: see
    `GaussianDiffusion.sample_with_prediction`)."""
    run = trained.config
    frames = run.denoiser.max_frames
    if not 2 <= request.num_frames <= frames:
        raise ValueError(f"a trajectory needs 2 to {frames} frames, got {request.num_frames}")
    diffusion = GaussianDiffusion.cosine(run.diffusion.num_steps).respaced(sample_steps or run.diffusion.sample_steps)
    scale = run.diffusion.guidance_scale if guidance_scale is None else guidance_scale
    mean, std = trained.mean.to(device), trained.std.to(device)
    model = trained.model.to(device)
    lengths = torch.tensor([request.num_frames], device=device)
    start = torch.as_tensor(np.asarray(request.start, np.float32), device=device)[None]
    goal = torch.as_tensor(np.asarray(request.goal, np.float32), device=device)[None]
    batch = {"start": (start - mean) / std, "goal": (goal - mean) / std, "length": lengths,
             "valid": torch.arange(frames, device=device)[None] < lengths[:, None]}
    terms = [GuidanceTerm(guidance.goal, nav_goal_objective(goal, lengths))]
    if request.floor_map is not None:
        crop = request.floor_map.to(device, torch.float32)
        if uses_floor_map(run):
            batch["floor_map"] = crop[None, None]
        distance = outside_distance(crop, run.floor_crop.resolution, guidance.clearance)[None, None].to(device)
        terms.append(GuidanceTerm(guidance.collision, floor_collision_objective(distance, batch["valid"], run.floor_crop)))
    cond = model.prepare(nav_condition(batch, text_encoder.encode([request.text]).to(device)))
    blend = None
    if request.path is not None and request.blend != 1.0:
        path = torch.as_tensor(np.asarray(request.path, np.float32), device=device)[None]
        blend = path_blend(path, request.blend, mean, std, request.blend_to)
    outputs = diffusion.sample_with_prediction(
        classifier_free(model, scale), (1, frames, len(mean)), cond, known=cond["known"],
        known_mask=cond["known_mask"], x0_guidance=x0_guidance(terms, mean, std), x0_correction=blend,
        generator=generators(seed, [request.sample_id]), sampler=sampler, device=device)
    root, predicted = ((x * std + mean)[0, : request.num_frames].cpu().numpy().astype(np.float32) for x in outputs)
    return root, predicted
