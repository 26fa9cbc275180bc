"""`make train`: nav-base, then nav-scene on it, sampling of a split with both, and metrics.

Each stage's outputs go under RUNS (`nav-base/`, `nav-scene/` with checkpoints and their
config, `<stage>/<split>_samples.parquet`); a ledger `RUNS/stages.json` records the settings
and each finished stage's wall time, so a rerun skips finished stages, resumes a killed
training from its last checkpoint, and refuses a RUNS folder made with other settings.
`RUNS/metrics.json` is rewritten at the end of every run.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import torch

from contract.atomic import atomic_write_json
from contract.dataset import dataset_dir
from contract.tables import LOCO3DFRONT
from model.config import RunConfig, preset, with_stage
from model.evaluate import SplitEvaluator, summarise
from model.sample import SampleConfig, sample_to_parquet
from model.train import train

STAGES = ("nav-base", "nav-scene")
LEDGER = "stages.json"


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
        preset: model preset of both stages ("small" trains on a CPU).
        nav_base, nav_scene: per-stage step count, learning rate and batch size.
        split: the pairs sampled and scored.
        sample_steps: respaced denoising steps of the sampling (None: the checkpoint's).
        guidance_scale: classifier-free guidance of the sampling (None: the checkpoint's).
        workers: training processes (DDP through torchrun when > 1; the batch is split among
            them) and parallel sampling processes.
        threads: torch intra-op threads per process (1 on shared cores: a multi-threaded step
            waits at every op for its slowest thread, which is many times slower when another
            process holds a core).
        seed: global seed of training and sampling.
        text_encoder: overrides the preset's text encoder (e.g. "clip:DIR"; tests use "hash").
    """

    preset: str = "small"
    nav_base: StageSettings = field(default_factory=lambda: StageSettings(2000, batch_size=32))
    nav_scene: StageSettings = field(default_factory=lambda: StageSettings(1500, batch_size=32))
    split: str = "test"
    sample_steps: int | None = None
    guidance_scale: float | None = None
    workers: int = 2
    threads: int = 1
    seed: int = 0
    text_encoder: str | None = None

    def stage_config(self, stage: str) -> RunConfig:
        """The resolved run config of `stage` as each training process runs it (its share of
        the batch)."""
        settings = self.nav_base if stage == "nav-base" else self.nav_scene
        cfg = with_stage(preset(self.preset), stage)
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
                raise ValueError(f"{self.path}: RUNS was made with other settings ({stored['settings']}); "
                                 f"choose another RUNS folder or delete it")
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
    base = runs / "nav-base" / "last.pt" if stage == "nav-scene" else None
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


def _sample_stage(checkpoint: Path, dataset: Path, out: Path, sampling: SampleConfig, threads: int) -> None:
    torch.set_num_threads(threads)
    sample_to_parquet(checkpoint, dataset, out, sampling)


def _sample_stages(cfg: TrainPipelineConfig, dataset: Path, runs: Path) -> None:
    """Sample the split with both stages, in parallel processes when `cfg.workers` > 1."""
    sampling = SampleConfig(cfg.split, sample_steps=cfg.sample_steps, guidance_scale=cfg.guidance_scale, seed=cfg.seed)
    jobs = [(runs / s / "last.pt", dataset, samples_path(runs, s, cfg.split), sampling, cfg.threads) for s in STAGES]
    if cfg.workers == 1:
        for job in jobs:
            _sample_stage(*job)
        return
    with ProcessPoolExecutor(min(cfg.workers, len(jobs))) as pool:
        for future in [pool.submit(_sample_stage, *job) for job in jobs]:
            future.result()


def samples_path(runs: Path, stage: str, split: str) -> Path:
    """Where the pipeline writes a stage's samples."""
    return runs / stage / f"{split}_samples.parquet"


def run_train_pipeline(data: Path, runs: Path, cfg: TrainPipelineConfig = TrainPipelineConfig()) -> dict:
    """Train both stages on `DATA/loco3dfront` (`data` the data root), sample `cfg.split` with
    each, score samples and ground truth; writes and returns `RUNS/metrics.json`'s content."""
    data, runs = Path(data), Path(runs)
    dataset = dataset_dir(data, LOCO3DFRONT)
    runs.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    settings = dataclasses.asdict(cfg)
    ledger = _Ledger(runs, settings)
    seconds = {}
    for stage in STAGES:
        seconds[f"train {stage}"] = ledger.run(f"train {stage}", lambda s=stage: _train_stage(cfg, s, data, runs))
    seconds["sample"] = ledger.run("sample", lambda: _sample_stages(cfg, dataset, runs))
    start = time.perf_counter()
    evaluator = SplitEvaluator(dataset, cfg.split)
    metrics: dict = {"split": cfg.split, "dataset": str(dataset), "skipped_pairs": evaluator.skipped,
                     "ground_truth": summarise(evaluator.score(evaluator.ground_truth()))}
    for stage in STAGES:
        per_pair = evaluator.score(*evaluator.read_samples(samples_path(runs, stage, cfg.split)))
        per_pair.to_csv(runs / stage / f"{cfg.split}_metrics.csv", index=False)
        metrics[stage] = summarise(per_pair)
    seconds["metrics"] = round(time.perf_counter() - start, 1)
    seconds["total"] = round(sum(seconds.values()), 1)
    base, scene = metrics["nav-base"]["collision_ratio"], metrics["nav-scene"]["collision_ratio"]
    metrics["collision_reduction"] = 1.0 - scene / base if base > 0 else None
    metrics["settings"] = {"pipeline": settings,
                           **{stage: json.loads((runs / stage / "config.json").read_text()) for stage in STAGES}}
    metrics["wall_seconds"] = seconds
    atomic_write_json(runs / "metrics.json", metrics, sort_keys=False)
    return metrics
