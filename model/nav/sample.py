"""Generate root trajectories for the pairs of a split from a checkpoint and write Parquet."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import torch

from contract.parquet import conform_table, write_table_file
from contract.tables import NAV_SAMPLES
from model.core.checkpoint import TrainedModel
from model.core.data import Progress
from model.core.diffusion import GaussianDiffusion, classifier_free
from model.core.guidance import GuidanceTerm, x0_guidance
from model.core.seeds import generators
from model.core.text import TextEncoder, build_text_encoder
from model.nav.data import NavPairDataset, collate
from model.nav.guidance import floor_collision_objective, nav_goal_objective
from model.nav.network import nav_condition, uses_floor_map


@dataclass
class SampleConfig:
    """Sampling options.

    Args:
        split: which pairs to condition on.
        limit: at most this many pairs (in shard order); None = all.
        sample_steps: respaced denoising steps (None = the checkpoint's `diffusion.sample_steps`).
        guidance_scale: classifier-free guidance (None = the checkpoint's).
        batch_size: trajectories per forward pass.
        seed: global seed; each pair's noise comes from (seed, sample_id).
        goal_weight: test-time goal guidance J_g on the last frame (0: off; the paper: 30).
        collision_weight: test-time floor collision guidance J_c (0: off; the paper: 1000; needs
            a scene checkpoint's floor maps).
        device: where the network runs ("cuda" when available by default).
    """

    split: str = "test"
    limit: int | None = None
    sample_steps: int | None = None
    guidance_scale: float | None = None
    batch_size: int = 32
    seed: int = 0
    goal_weight: float = 0.0
    collision_weight: float = 0.0
    device: str = "cuda" if torch.cuda.is_available() else "cpu"


def sample_trajectories(trained: TrainedModel, dataset: NavPairDataset, cfg: SampleConfig,
                        text: TextEncoder, progress: Progress | None = None) -> pa.Table:
    """One row per pair: `sample_id`, `text`, `num_frames`, `root` (T*5 float32, canonical metres,
    start and goal imposed) and `root_predicted` (the model's own x0 at the last denoising step,
    before the imposition: goal errors are measured on it). `progress(n)` hears of every batch."""
    run = trained.config
    diffusion = GaussianDiffusion.cosine(run.diffusion.num_steps).respaced(cfg.sample_steps or run.diffusion.sample_steps)
    scale = run.diffusion.guidance_scale if cfg.guidance_scale is None else cfg.guidance_scale
    model = trained.model.to(cfg.device)
    denoiser = classifier_free(model, scale)
    count = len(dataset) if cfg.limit is None else min(cfg.limit, len(dataset))
    rows: dict[str, list] = {name: [] for name in NAV_SAMPLES.names}
    for begin in range(0, count, cfg.batch_size):
        batch = collate([dataset[i] for i in range(begin, min(begin + cfg.batch_size, count))],
                        pad_to=run.denoiser.max_frames)
        batch = {k: v.to(cfg.device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
        cond = model.prepare(nav_condition(batch, text.encode(batch["texts"]).to(cfg.device)))
        goal = batch["goal"] * trained.std.to(cfg.device) + trained.mean.to(cfg.device)
        terms = [GuidanceTerm(cfg.goal_weight, nav_goal_objective(goal, batch["length"]))]
        if "floor_distance" in batch:
            terms.append(GuidanceTerm(cfg.collision_weight, floor_collision_objective(
                batch["floor_distance"], batch["valid"], run.floor_crop)))
        outputs = diffusion.sample_with_prediction(
            denoiser, tuple(batch["root"].shape), cond, known=cond["known"], known_mask=cond["known_mask"],
            x0_guidance=x0_guidance(terms, trained.mean.to(cfg.device), trained.std.to(cfg.device)),
            generator=generators(cfg.seed, batch["sample_ids"]), device=cfg.device)
        root, predicted = ((x.cpu() * trained.std + trained.mean).numpy().astype(np.float32)
                           for x in outputs)
        for i, length in enumerate(batch["length"].tolist()):
            rows["sample_id"].append(batch["sample_ids"][i])
            rows["text"].append(batch["texts"][i])
            rows["num_frames"].append(length)
            rows["root"].append(root[i, :length].ravel())
            rows["root_predicted"].append(predicted[i, :length].ravel())
        if progress is not None:
            progress(len(batch["sample_ids"]))
    return conform_table(rows, NAV_SAMPLES, "samples")


def sample_to_parquet(trained: TrainedModel, data: Path, out: Path, cfg: SampleConfig,
                      text: TextEncoder | None = None, progress: Progress | None = None) -> Path:
    """Sample the pairs of `cfg.split` under `data` with `trained`, write `out` (Parquet)."""
    run = trained.config
    dataset = NavPairDataset(data, cfg.split, run.floor_crop if uses_floor_map(run) or cfg.collision_weight else None,
                             run.denoiser.max_frames, cfg.seed, (trained.mean, trained.std),
                             floor_distance=bool(cfg.collision_weight))
    with torch.no_grad():
        table = sample_trajectories(trained, dataset, cfg, text or build_text_encoder(run.text_encoder), progress)
    write_table_file(Path(out), table, NAV_SAMPLES)
    return Path(out)
