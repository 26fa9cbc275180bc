"""`make train`: nav-base, nav-scene on it, body-base, body-object on it; then the split sampled
with both navigation stages, the nav-scene samples lifted to whole bodies, and the SAMP
augmentation's split generated with both full-body stages; metrics of all of it.

Each stage's outputs go under RUNS (`<stage>/` with checkpoints and their config,
`<stage>/<split>_samples.parquet`, `lift/<split>_samples.parquet`); a ledger `RUNS/stages.json`
records the settings and each finished stage's wall time, so a rerun skips finished stages,
resumes a killed training from its last checkpoint, and refuses a RUNS folder made with other
settings. `RUNS/metrics.json` is rewritten at the end of every run.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import torch

from contract.atomic import atomic_write_json
from contract.dataset import dataset_dir, open_dataset
from contract.errors import DatasetError
from contract.parquet import read_table_file
from contract.tables import BODY_SAMPLES, INTERACTION_SAMPLES, LOCO3DFRONT, PAIRS, SAMPAUG
from model.body import metrics as body_metrics
from model.body.interact import interactions_to_parquet
from model.body.lift import lift_to_parquet
from model.body.sampling import BodySampleConfig
from model.core.config import LIFT_FOOT_PLANTING, RunConfig, preset
from model.core.data import Progress
from model.nav.metrics import SplitEvaluator, summarise
from model.nav.sample import SampleConfig, sample_to_parquet
from model.stages.registry import BASE_STAGES, needs_base_checkpoint
from model.stages.train import train
from model.stages.trained import model_from_checkpoint
from motion.features import features_to_joints
from motion.root import features_to_root
from pipelines.checks import UsageError
from pipelines.jobs import Job, run_jobs

NAV = ("nav-base", "nav-scene")
BODY = ("body-base", "body-object")
STAGES = NAV + BODY
LEDGER = "stages.json"


def settings_key(stage: str) -> str:
    """The field of `TrainPipelineConfig` (and key of the ledger's settings) of `stage`."""
    return stage.replace("-", "_")


def trained_batch_size(runs: Path, stage: str) -> int | None:
    """The global batch `make train` trained `stage` with (RUNS/stages.json), None without one."""
    ledger = runs / LEDGER
    return json.loads(ledger.read_text())["settings"][settings_key(stage)]["batch_size"] if ledger.is_file() else None
LIFT = "lift"


@dataclass
class StageSettings:
    """Per-stage overrides of the preset's `train` section (None keeps the preset's value).

    Args:
        steps: optimisation steps.
        lr: learning rate.
        batch_size: the global batch, split among the workers.
    """

    steps: int | None = None
    lr: float | None = None
    batch_size: int | None = None


@dataclass
class TrainPipelineConfig:
    """What `make train` runs.

    Args:
        preset: model preset of every stage ("small" trains on a CPU).
        nav_base, nav_scene, body_base, body_object: per-stage step count, learning rate and
            batch size.
        body: also train, sample and score the full-body stages.
        split: the pairs (and SAMP augmentation rows) sampled and scored.
        sample_steps: respaced denoising steps of the sampling (None: the checkpoint's).
        guidance_scale: classifier-free guidance of the sampling (None: the checkpoint's).
        foot_planting: stiffness of the foot planting of the lifting (`model.body.foot_planting`; 0: none).
        workers: training processes (DDP through torchrun when > 1; the batch is split among
            them) and parallel sampling processes.
        threads: torch intra-op threads per process (1 on shared cores: a multi-threaded step
            waits at every op for its slowest thread, which is many times slower when another
            process holds a core).
        seed: global seed of training and sampling.
        text_encoder: overrides the preset's text encoder (e.g. "clip:DIR"; tests use "hash").
    """

    preset: str = "small"
    nav_base: StageSettings = field(default_factory=lambda: StageSettings(6000, batch_size=32))
    nav_scene: StageSettings = field(default_factory=lambda: StageSettings(1500, batch_size=32))
    body_base: StageSettings = field(default_factory=lambda: StageSettings(3500, batch_size=32))
    body_object: StageSettings = field(default_factory=lambda: StageSettings(1200, batch_size=16))
    body: bool = True
    split: str = "test"
    sample_steps: int | None = None
    guidance_scale: float | None = None
    foot_planting: float = LIFT_FOOT_PLANTING
    workers: int = 2
    threads: int = 1
    seed: int = 0
    text_encoder: str | None = None

    def stage_config(self, stage: str) -> RunConfig:
        """The resolved run config of `stage` as each training process runs it (its share of
        the batch)."""
        settings = getattr(self, settings_key(stage))
        cfg = preset(self.preset, stage)
        cfg.train.seed = self.seed
        if settings.steps is not None:
            cfg.train.steps = settings.steps
        if settings.lr is not None:
            cfg.train.lr = settings.lr
        if settings.batch_size is not None:
            if settings.batch_size % self.workers:
                raise ValueError(f"{stage}: batch size {settings.batch_size} does not split into {self.workers} workers")
            cfg.train.batch_size = settings.batch_size // self.workers
        if self.text_encoder is not None:
            cfg.text_encoder = self.text_encoder
        return cfg


class _Ledger:
    """`RUNS/stages.json`: the settings and the seconds of every finished stage."""

    def __init__(self, runs: Path, settings: dict) -> None:
        self.path = runs / LEDGER
        self.data = {"settings": settings, "seconds": {}}
        if self.path.is_file():
            stored = json.loads(self.path.read_text())
            if stored["settings"] != settings:
                changed = sorted(k for k in settings.keys() | stored["settings"].keys()
                                 if settings.get(k) != stored["settings"].get(k))
                raise UsageError(f"{self.path}: RUNS was made with other settings ({', '.join(changed)}: "
                                 f"{ {k: stored['settings'].get(k) for k in changed} }); choose another "
                                 f"RUNS folder or delete it")
            self.data = stored
        else:
            self._write()

    def run(self, name: str, work: Callable[[], object]) -> float:
        """Run `work` unless `name` is finished; returns the stage's wall seconds."""
        seconds = self.data["seconds"]
        if name not in seconds:
            start = time.perf_counter()
            work()
            seconds[name] = round(time.perf_counter() - start, 1)
            self._write()
        return seconds[name]

    def _write(self) -> None:
        atomic_write_json(self.path, self.data, sort_keys=False)


LAUNCH_CONFIG = "launch_config.json"


def _train_stage(cfg: TrainPipelineConfig, stage: str, data: Path, runs: Path) -> None:
    """Train (or resume) one stage into RUNS/<stage>: in this process, or in `cfg.workers`
    torchrun processes that read the resolved config from RUNS/<stage>/launch_config.json."""
    out = runs / stage
    run_config = cfg.stage_config(stage)
    base = runs / BASE_STAGES[stage] / "last.pt" if needs_base_checkpoint(run_config) else None
    resume = (out / "last.pt").is_file()
    if cfg.workers == 1:
        train(run_config, data, out, resume=resume, base=base)
        return
    out.mkdir(parents=True, exist_ok=True)
    run_config.write_json(out / LAUNCH_CONFIG)
    command = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc-per-node", str(cfg.workers),
               "-m", "pipelines", "train-stage", "--config-file", str(out / LAUNCH_CONFIG),
               "--data", str(data), "--out", str(out)]
    if base is not None:
        command += ["--base", str(base)]
    if resume:
        command.append("--resume")
    subprocess.run(command, check=True, env={**os.environ, "OMP_NUM_THREADS": str(cfg.threads)})


def _sample_nav(checkpoint: Path, dataset: Path, out: Path, sampling: SampleConfig, threads: int,
                progress: Progress) -> None:
    torch.set_num_threads(threads)
    sample_to_parquet(model_from_checkpoint(checkpoint), dataset, out, sampling, progress=progress)


def _lift(checkpoint: Path, trajectories: Path, dataset: Path, out: Path, sampling: BodySampleConfig,
          threads: int, progress: Progress) -> None:
    torch.set_num_threads(threads)
    lift_to_parquet(model_from_checkpoint(checkpoint), trajectories, dataset, out, sampling, progress=progress)


def _interact(checkpoint: Path, dataset: Path, split: str, out: Path, sampling: BodySampleConfig, threads: int,
              progress: Progress) -> None:
    torch.set_num_threads(threads)
    interactions_to_parquet(model_from_checkpoint(checkpoint), dataset, split, out, sampling, progress=progress)


def split_rows(dataset: Path, table: str, split: str, limit: int | None = None) -> int:
    """Rows of a finished build's table in `split` (the first `limit`): a progress bar's total."""
    rows = open_dataset(dataset).manifest.num_rows(table, split)
    return rows if limit is None else min(rows, limit)


def _sample_stages(cfg: TrainPipelineConfig, data: Path, runs: Path) -> None:
    """Sample the split with both navigation stages, then lift the nav-scene samples and generate
    the SAMP augmentation's split with both full-body stages (in parallel processes when
    `cfg.workers` > 1)."""
    dataset, sampaug = dataset_dir(data, LOCO3DFRONT), dataset_dir(data, SAMPAUG)
    pairs = split_rows(dataset, "pairs", cfg.split)
    sampling = SampleConfig(cfg.split, sample_steps=cfg.sample_steps, guidance_scale=cfg.guidance_scale, seed=cfg.seed)
    run_jobs([Job(_sample_nav, (runs / s / "last.pt", dataset, samples_path(runs, s, cfg.split), sampling, cfg.threads),
                  pairs) for s in NAV], cfg.workers, f"make train: {cfg.split} trajectories", "pair")
    if not cfg.body:
        return
    body = BodySampleConfig(sample_steps=cfg.sample_steps, guidance_scale=cfg.guidance_scale, seed=cfg.seed)
    checkpoint = {stage: runs / stage / "last.pt" for stage in BODY}
    jobs = [Job(_lift, (checkpoint["body-base"], samples_path(runs, "nav-scene", cfg.split), dataset,
                        samples_path(runs, LIFT, cfg.split), dataclasses.replace(body, foot_planting=cfg.foot_planting),
                        cfg.threads), pairs)]
    interactions = split_rows(sampaug, "interactions", cfg.split)
    jobs += [Job(_interact, (checkpoint[s], sampaug, cfg.split, samples_path(runs, s, cfg.split), body, cfg.threads),
                 interactions) for s in BODY]
    run_jobs(jobs, cfg.workers, f"make train: {cfg.split} bodies", "motion")


def samples_path(runs: Path, stage: str, split: str) -> Path:
    """Where the pipeline writes a stage's samples."""
    return runs / stage / f"{split}_samples.parquet"


def _body_metrics(cfg: TrainPipelineConfig, data: Path, runs: Path) -> dict:
    """Lifting (pelvis distance, foot skating against the same pairs' ground truth) and
    interactions (ground truth, body-base, body-object); per-sample CSVs beside the samples."""
    split = cfg.split
    lifted = body_metrics.lifting_metrics(read_table_file(samples_path(runs, LIFT, split), BODY_SAMPLES).to_pylist())
    lifted.to_csv(runs / LIFT / f"{split}_metrics.csv", index=False)
    pairs = open_dataset(dataset_dir(data, LOCO3DFRONT)).table("pairs", split, columns=["sample_id", "num_frames", "features"])
    lifted_ids = set(lifted["sample_id"])
    truth = []
    for row in pairs.to_pylist():
        if row["sample_id"] in lifted_ids:
            features = PAIRS.array(row, "features")
            truth.append({"sample_id": row["sample_id"], "num_frames": row["num_frames"], "features": features,
                          "root": features_to_root(features), "joints": features_to_joints(features)})
    truth_summary = body_metrics.summarise_lifting(body_metrics.lifting_metrics(truth))
    result: dict = {"lift": {**body_metrics.summarise_lifting(lifted),
                             **{f"ground_truth_{name}": value for name, value in truth_summary.items()
                                if name not in ("samples", "frames")}}}
    sampaug = open_dataset(dataset_dir(data, SAMPAUG), SAMPAUG)
    rows = sampaug.table("interactions", split, columns=["sample_id", "num_frames", "root", "joints_world", "model_id",
                                                         "object_to_world", "goal_root", "features"]).to_pylist()
    by_id = {r["sample_id"]: r for r in rows}
    future = str(sampaug.source_folder("future"))
    interaction = {"ground_truth": body_metrics.summarise_interactions(body_metrics.interaction_metrics(rows, by_id, future))}
    for stage in BODY:
        samples = read_table_file(samples_path(runs, stage, split), INTERACTION_SAMPLES).to_pylist()
        per_sample = body_metrics.interaction_metrics(samples, by_id, future)
        per_sample.to_csv(runs / stage / f"{split}_metrics.csv", index=False)
        interaction[stage] = body_metrics.summarise_interactions(per_sample)
    base, branch = (interaction[s]["penetration_ratio"] for s in BODY)
    interaction["penetration_reduction"] = 1.0 - branch / base if base > 0 else None
    result["interaction"] = interaction
    return result


def _check_interaction_splits(data: Path, splits: tuple[str, ...]) -> None:
    """DatasetError, before any training, when a SAMP augmentation split the full-body stages
    train on or score has no rows (naming the rejects behind it)."""
    sampaug = open_dataset(dataset_dir(data, SAMPAUG), SAMPAUG)
    for split in splits:
        if sampaug.table("interactions", split, columns=["sample_id"]).num_rows == 0:
            reasons = sampaug.table("rejects", split, columns=["reason"]).column("reason").value_counts().to_pylist()
            counts = ", ".join(f"{r['values']} {r['counts']}" for r in reasons) or "no rejects either"
            raise DatasetError(f"{sampaug.root}: the {split!r} split has no interactions ({counts}); "
                               "rebuild it with more takes or chairs, or train with --no-body")


def run_train_pipeline(data: Path, runs: Path, cfg: TrainPipelineConfig = TrainPipelineConfig()) -> dict:
    """Train the stages on the datasets under the data root `data`, sample `cfg.split` with each,
    score samples and ground truth; writes and returns `RUNS/metrics.json`'s content."""
    data, runs = Path(data), Path(runs)
    dataset = dataset_dir(data, LOCO3DFRONT)
    if cfg.body:
        _check_interaction_splits(data, ("train", cfg.split))
    runs.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    settings = dataclasses.asdict(cfg)
    ledger = _Ledger(runs, settings)
    seconds = {}
    stages = STAGES if cfg.body else NAV
    for stage in stages:
        seconds[f"train {stage}"] = ledger.run(f"train {stage}", lambda s=stage: _train_stage(cfg, s, data, runs))
    seconds["sample"] = ledger.run("sample", lambda: _sample_stages(cfg, data, runs))
    start = time.perf_counter()
    evaluator = SplitEvaluator(dataset, cfg.split)
    metrics: dict = {"split": cfg.split, "dataset": str(dataset), "skipped_pairs": evaluator.skipped,
                     "ground_truth": summarise(evaluator.score(evaluator.ground_truth()))}
    for stage in NAV:
        per_pair = evaluator.score(*evaluator.read_samples(samples_path(runs, stage, cfg.split)))
        per_pair.to_csv(runs / stage / f"{cfg.split}_metrics.csv", index=False)
        metrics[stage] = summarise(per_pair)
    base, scene = metrics["nav-base"]["collision_ratio"], metrics["nav-scene"]["collision_ratio"]
    metrics["collision_reduction"] = 1.0 - scene / base if base > 0 else None
    if cfg.body:
        metrics.update(_body_metrics(cfg, data, runs))
    seconds["metrics"] = round(time.perf_counter() - start, 1)
    seconds["total"] = round(sum(seconds.values()), 1)
    metrics["settings"] = {"pipeline": settings,
                           **{stage: json.loads((runs / stage / "config.json").read_text()) for stage in stages}}
    metrics["wall_seconds"] = seconds
    atomic_write_json(runs / "metrics.json", metrics, sort_keys=False)
    return metrics
