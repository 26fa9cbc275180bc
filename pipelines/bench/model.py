"""Benchmark of the model on CPU: loader, training per stage, sampling time per trajectory, and
the same for the full-body stages (training samples/s, seconds per interaction motion).

Each function returns a dict.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from contract.dataset import dataset_dir, open_dataset
from contract.tables import LOCO3DFRONT, SAMPAUG
from model.body.interact import interaction_request
from model.body.sampling import BodySampleConfig, generate_bodies
from model.core.config import RunConfig, preset
from model.core.data import StepBatchSampler
from model.core.diffusion import GaussianDiffusion, classifier_free
from model.core.text import build_text_encoder
from model.nav.data import NavPairDataset, collate
from model.nav.network import nav_condition, uses_floor_map
from model.stages.train import Trainer
from model.stages.trained import model_from_checkpoint
from model.synthetic import SyntheticConfig, write_synthetic_dataset, write_synthetic_interactions
from pipelines.bench.targets import BenchTargets


def loader_throughput(data: Path, cfg: RunConfig, batches: int = 20) -> dict:
    """Floor-map crops resampled per second (cache empty; with their distance maps when the
    preset trains with the collision term), and the nav-scene training loader's samples/s (crops
    cached after their first use, as in training)."""
    distances = cfg.train.collision_weight > 0
    dataset = NavPairDataset(data, "train", cfg.floor_crop, cfg.denoiser.max_frames, cfg.train.seed,
                             floor_distance=distances)
    start = time.perf_counter()
    for index in range(len(dataset)):
        if distances:
            dataset.distance(index)  # resamples the crop first
        else:
            dataset.crop(index)
    crops_per_s = len(dataset) / (time.perf_counter() - start)
    sampler = StepBatchSampler(len(dataset), cfg.train.batch_size, cfg.train.seed)
    loader = iter(DataLoader(dataset, batch_sampler=sampler, collate_fn=collate))
    start = time.perf_counter()
    for _ in range(batches):
        next(loader)
    return {"loader_crops_per_s": crops_per_s,
            "loader_samples_per_s": batches * cfg.train.batch_size / (time.perf_counter() - start)}


def stage_configs(config: str, text_encoder: str, stages: tuple[str, str]) -> list[RunConfig]:
    """Preset `config`'s run configs of `stages`, reading texts with `text_encoder`."""
    configs = [preset(config, stage) for stage in stages]
    for cfg in configs:
        cfg.text_encoder = text_encoder
    return configs


def train_throughput(data: Path, configs: list[RunConfig], run_dir: Path, steps: int = 5) -> dict:
    """Training samples/s of a base stage and of the stage trained on it (`configs` in that
    order: nav-scene's ControlNet branch, or the body-object branch) on the data root `data`,
    trained into `run_dir/<stage>`."""
    result = {}
    for stage_cfg in configs:
        stage = stage_cfg.stage
        stage_cfg.train.steps, stage_cfg.train.log_every = steps, steps
        trainer = Trainer(stage_cfg, data, Path(run_dir) / stage)
        start = time.perf_counter()
        trainer.run()
        result[f"train_samples_per_s_{stage}"] = steps * stage_cfg.train.batch_size / (time.perf_counter() - start)
    return result


def sampling_time(checkpoint: Path, data: Path, step_counts: tuple[int, ...] = (1000, 100, 50)) -> dict:
    """Seconds per trajectory (batch of one, classifier-free guidance) at each step count."""
    trained = model_from_checkpoint(checkpoint)
    run = trained.config
    dataset = NavPairDataset(data, "test", run.floor_crop if uses_floor_map(run) else None,
                             run.denoiser.max_frames, 0, (trained.mean, trained.std))
    batch = collate([dataset[0]])
    text = build_text_encoder(run.text_encoder)
    cond = trained.model.prepare(nav_condition(batch, text.encode(batch["texts"])))
    denoiser = classifier_free(trained.model, run.diffusion.guidance_scale)
    base = GaussianDiffusion.cosine(run.diffusion.num_steps)
    result = {}
    for steps in step_counts:
        diffusion = base.respaced(steps)
        start = time.perf_counter()
        diffusion.sample(denoiser, tuple(batch["root"].shape), cond, known=cond["known"],
                         known_mask=cond["known_mask"], generator=torch.Generator().manual_seed(0))
        result[f"sample_s_per_trajectory_{steps}_steps"] = time.perf_counter() - start
    return result


def run_all(data: Path | None = None, config: str = "small", text_encoder: str = "minilm",
            train_steps: int = 5, targets: BenchTargets = BenchTargets()) -> dict:
    """All numbers for one preset; `data` (a data root holding loco3dfront/) None writes a
    synthetic dataset to a temporary folder.
    `loader_over_training` compares the loader with the faster training stage (target:
    `targets.loader_over_training`, recorded as `loader_over_training_target`)."""
    configs = stage_configs(config, text_encoder, ("nav-base", "nav-scene"))
    cfg = configs[0]
    with tempfile.TemporaryDirectory() as tmp:
        # Enough training pairs for the preset's batches (with length bucketing, whole batches).
        toy = SyntheticConfig(pairs_per_split=(4 * cfg.train.batch_size, 6, 6))
        data = Path(data) if data else write_synthetic_dataset(Path(tmp) / "data" / LOCO3DFRONT, toy).parent
        dataset = dataset_dir(data, LOCO3DFRONT)
        result = {"config": config, "batch_size": cfg.train.batch_size, "threads": torch.get_num_threads()}
        result.update(loader_throughput(dataset, cfg))
        run = Path(tmp) / "runs"
        result.update(train_throughput(data, configs, run, train_steps))
        result.update(sampling_time(run / "nav-scene" / "last.pt", dataset))
    fastest = max(result[f"train_samples_per_s_{stage}"] for stage in ("nav-base", "nav-scene"))
    result["loader_over_training"] = result["loader_samples_per_s"] / fastest
    result["loader_over_training_target"] = targets.loader_over_training
    result["loader_at_least_5x_training"] = result["loader_over_training"] >= targets.loader_over_training
    return result


def body_sampling_time(checkpoint: Path, data: Path, step_counts: tuple[int, ...] = (1000, 100, 50)) -> dict:
    """Seconds per interaction motion (batch of one, classifier-free guidance, the object branch
    recomputing B^n at every step) at each step count, for the first row of `data`'s
    SAMP augmentation."""
    trained = model_from_checkpoint(checkpoint)
    row = open_dataset(dataset_dir(data, SAMPAUG), SAMPAUG).table("interactions").slice(0, 1).to_pylist()[0]
    request = interaction_request(row, trained.config.object.basis_points)
    text = build_text_encoder(trained.config.text_encoder)
    result = {"body_frames": int(row["num_frames"])}
    for steps in step_counts:
        start = time.perf_counter()
        generate_bodies(trained, [request], BodySampleConfig(sample_steps=steps, device="cpu"), text)
        result[f"body_sample_s_per_motion_{steps}_steps"] = time.perf_counter() - start
    return result


def run_body(config: str = "small", text_encoder: str = "minilm", train_steps: int = 5) -> dict:
    """Full-body numbers for one preset on synthetic Loco-3D-FRONT pairs and SAMP augmentation
    rows: body-base and body-object training samples/s, body-object seconds per motion."""
    configs = stage_configs(config, text_encoder, ("body-base", "body-object"))
    cfg = configs[0]
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        toy = SyntheticConfig(pairs_per_split=(4 * cfg.train.batch_size, 6, 6))
        write_synthetic_dataset(data / LOCO3DFRONT, toy)
        write_synthetic_interactions(data / SAMPAUG, toy, cfg.object.basis_points)
        result = {"config": config, "batch_size": cfg.train.batch_size, "threads": torch.get_num_threads()}
        run = Path(tmp) / "runs"
        result.update(train_throughput(data, configs, run, train_steps))
        result.update(body_sampling_time(run / "body-object" / "last.pt", data))
    return result
