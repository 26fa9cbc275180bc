"""Training loop of every stage (`model.stages.registry`): AdamW, EMA weights, checkpoints, loss CSV, DDP.

Randomness (noise, timesteps, text dropout, network dropout) is re-seeded at every step from
(seed, rank, step) and the data order is a function of the step, so a resumed run continues
exactly as an uninterrupted one. Runs unchanged under `torchrun` (gloo on CPU, nccl on GPU).

loss.csv has the columns step, total (the optimised loss), then the other terms of
`GaussianDiffusion.training_loss` (mse, x0_mse, known_mse, velocity and acceleration when their
weights are set, the stage's penalties with a weight: nav-scene's collision, the body stages'
foot_contact, the object branch's penetration; see `loss_columns`), then samples_per_s; each
term is the mean over the `log_every` steps ending at `step` and over the ranks.
"""

from __future__ import annotations

import csv
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from torch.optim.swa_utils import AveragedModel
from torch.utils.data import DataLoader
from tqdm import tqdm

from model.core.checkpoint import load_checkpoint, run_config, save_checkpoint
from model.core.config import RunConfig
from model.core.data import StepBatchSampler
from model.core.diffusion import TEXT_DROPPED, GaussianDiffusion, loss_terms
from model.core.optim import ema_update, learning_rate
from model.core.seeds import step_seed
from model.core.text import CachedTextEncoder, TextEncoder, build_text_encoder
from model.stages.registry import BASE_STAGES, build_model, check_stage, needs_base_checkpoint, stage_data

LEGACY_LOSS_COLUMNS = ["step", "loss", "samples_per_s"]  # loss.csv before the loss was split into terms
TEXT_CACHE = "text_embeddings.pt"


@dataclass(frozen=True)
class DistInfo:
    """This process's place in the job."""

    rank: int
    world: int
    device: torch.device

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def init_distributed() -> DistInfo:
    """Join the process group when launched by torchrun (WORLD_SIZE > 1)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    cuda = torch.cuda.is_available()
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if cuda else "gloo")
    rank = dist.get_rank() if world > 1 else 0
    device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0"))) if cuda else torch.device("cpu")
    return DistInfo(rank, world, device)


def default_base_checkpoint(out: Path, stage: str = "nav-scene") -> Path:
    """Where a stage looks for its base without --base: RUN/../<base stage>/last.pt."""
    return Path(out).resolve().parent / BASE_STAGES[stage] / "last.pt"


def _with_base(cfg: RunConfig, base: Path) -> tuple[RunConfig, dict, tuple[torch.Tensor, torch.Tensor]]:
    """`cfg` with its base's denoiser, diffusion and text encoder; the base's EMA weights and
    normalisation."""
    data = load_checkpoint(base)
    base_cfg = run_config(base, data)
    expected = BASE_STAGES[cfg.stage]
    if base_cfg.stage != expected:
        raise ValueError(f"{base}: expected a {expected} checkpoint, got stage {base_cfg.stage!r}")
    cfg.denoiser, cfg.diffusion, cfg.text_encoder = base_cfg.denoiser, base_cfg.diffusion, base_cfg.text_encoder
    cfg.base_checkpoint = str(base)
    return cfg, data["ema"], (data["x0_mean"], data["x0_std"])


def loss_columns(terms: list[str]) -> list[str]:
    """loss.csv's header for the `training_loss` keys `terms`: step, total, each other term,
    samples_per_s."""
    return ["step", "total", *(t for t in terms if t != "total"), "samples_per_s"]


def _loss_log(out: Path, resume_step: int | None, columns: list[str]) -> None:
    """Create loss.csv, or on resume keep only rows up to the resumed step.

    A loss.csv of the old format (step, loss, samples_per_s) is rewritten in the new one: its
    `loss` becomes `total` and the terms it did not log are left empty. Any other header that
    differs from `columns` is refused (the run would mix columns of different meaning).
    """
    path = out / "loss.csv"
    rows = []
    if resume_step is not None and path.is_file():
        with path.open() as f:
            reader = csv.DictReader(f)
            header = reader.fieldnames or []
            if header == LEGACY_LOSS_COLUMNS:
                rows = [{"step": r["step"], "total": r["loss"], "samples_per_s": r["samples_per_s"]} for r in reader]
            elif header == columns:
                rows = list(reader)
            else:
                raise ValueError(f"{path} has columns {header}, this run logs {columns}: "
                                 "move the file away to resume")
        rows = [r for r in rows if int(r["step"]) <= resume_step]
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, columns, restval="")
        writer.writeheader()
        writer.writerows(rows)


def _append_loss(out: Path, columns: list[str], row: dict) -> None:
    with (out / "loss.csv").open("a", newline="") as f:
        csv.DictWriter(f, columns).writerow(row)


class Trainer:
    """One training run of `cfg` on the datasets under the data root `data`, writing into `out`.

    Args:
        resume: continue from `out/last.pt` with its saved config (`cfg` is then ignored).
        steps: overrides `train.steps` (e.g. to extend a resumed run).
        base: nav-base checkpoint for ControlNet fine-tuning (default `default_base_checkpoint`).
        text_encoder: overrides `cfg.text_encoder` (tests pass a hashing encoder).
    """

    def __init__(self, cfg: RunConfig, data: Path, out: Path, *, resume: bool = False,
                 base: Path | None = None, steps: int | None = None,
                 text_encoder: TextEncoder | None = None) -> None:
        self.dist = init_distributed()
        self.out = Path(out)
        resumed = None
        if resume:
            resumed = load_checkpoint(self.out / "last.pt")
            cfg = run_config(self.out / "last.pt", resumed)
        elif (self.out / "last.pt").exists():
            raise FileExistsError(f"{self.out / 'last.pt'} exists: pass --resume or choose another --out")
        base_state, stats = None, None
        if resumed is not None:
            stats = (resumed["x0_mean"], resumed["x0_std"])
        elif needs_base_checkpoint(cfg):
            cfg, base_state, stats = _with_base(cfg, Path(base) if base else default_base_checkpoint(self.out, cfg.stage))
        if steps is not None:
            cfg.train.steps = steps
        self.text = text_encoder or build_text_encoder(cfg.text_encoder, self.out / TEXT_CACHE)
        if resumed is None and base_state is None:
            cfg.denoiser.text_dim = self.text.dim
        elif cfg.denoiser.text_dim != self.text.dim:
            raise ValueError(f"text encoder gives {self.text.dim}-d embeddings, the model expects "
                             f"{cfg.denoiser.text_dim} ({cfg.text_encoder})")
        check_stage(cfg)
        self.cfg = cfg
        tc = cfg.train
        self.data = stage_data(cfg, data, self.dist.device, stats)
        torch.manual_seed(tc.seed)
        model = build_model(cfg, self.data.mean, self.data.std, base_state, self.data.basis).to(self.dist.device)
        self.ema = AveragedModel(model, avg_fn=ema_update(tc.ema_decay), use_buffers=True)
        self.trainable = [p for p in model.parameters() if p.requires_grad]
        self.optimizer = torch.optim.AdamW(self.trainable, lr=tc.lr, weight_decay=tc.weight_decay)
        self.model = model
        self.step = 0
        if resumed is not None:
            model.load_state_dict(resumed["model"])
            self.ema.module.load_state_dict(resumed["ema"])
            self.ema.n_averaged.fill_(resumed["ema_count"])
            self.optimizer.load_state_dict(resumed["optimizer"])
            self.step = int(resumed["step"])
        self.wrapped: nn.Module = model
        if self.dist.world > 1:
            ids = [self.dist.device.index] if self.dist.device.type == "cuda" else None
            self.wrapped = DistributedDataParallel(model, device_ids=ids)
        self.diffusion = GaussianDiffusion.cosine(cfg.diffusion.num_steps)
        self.loss_terms = loss_terms(tc.velocity_weight, [p.name for p in self.data.penalties], tc.acceleration_weight)
        self.loss_columns = loss_columns(self.loss_terms)
        if self.dist.is_main:
            self.out.mkdir(parents=True, exist_ok=True)
            cfg.write_json(self.out / "config.json")
            _loss_log(self.out, self.step if resumed is not None else None, self.loss_columns)

    def _loader(self) -> DataLoader:
        tc = self.cfg.train
        sampler = StepBatchSampler(len(self.data.dataset), tc.batch_size, tc.seed, self.step,
                                   self.dist.rank, self.dist.world, self.data.lengths, tc.bucket_batches)
        return DataLoader(self.data.dataset, batch_sampler=sampler, collate_fn=self.data.collate,
                          num_workers=tc.num_workers)

    def _loss(self, batch: dict) -> dict[str, torch.Tensor]:
        device = self.dist.device
        batch = {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
        generator = torch.Generator(device).manual_seed(step_seed(self.cfg.train.seed, self.dist.rank, self.step))
        torch.manual_seed(step_seed(self.cfg.train.seed + 1, self.dist.rank, self.step))
        drop = torch.rand(len(batch["texts"]), generator=generator, device=device)
        cond = self.data.condition(batch, self.text.encode(batch["texts"]).to(device), generator)
        cond[TEXT_DROPPED] = drop < self.cfg.denoiser.text_drop_prob
        tc = self.cfg.train
        penalties = [term.bind(batch) for term in self.data.penalties]
        return self.diffusion.training_loss(self.wrapped, batch[self.data.x0_key], cond, batch["valid"], generator,
                                            tc.known_weight, penalties, tc.velocity_weight, tc.acceleration_weight,
                                            self.data.channel_weight)

    def _mean_over_ranks(self, values: np.ndarray) -> np.ndarray:
        """The mean over ranks of each entry of `values`, in one all-reduce."""
        if self.dist.world == 1:
            return values
        tensor = torch.as_tensor(values, dtype=torch.float64, device=self.dist.device)
        dist.all_reduce(tensor)
        return tensor.cpu().numpy() / self.dist.world

    def save(self) -> None:
        """Write `last.pt` (and `step-XXXXXX.pt` at save intervals) on rank 0."""
        if not self.dist.is_main:
            return
        payload = {
            "config": self.cfg.to_dict(), "step": self.step, "model": self.model.state_dict(),
            "ema": self.ema.module.state_dict(), "ema_count": int(self.ema.n_averaged),
            "optimizer": self.optimizer.state_dict(),
            "x0_mean": self.data.mean, "x0_std": self.data.std,
        }
        save_checkpoint(self.out / "last.pt", payload)
        if isinstance(self.text, CachedTextEncoder):
            self.text.save()
        if self.step % self.cfg.train.save_every == 0:
            save_checkpoint(self.out / f"step-{self.step:06d}.pt", payload)

    def run(self, progress: bool = True) -> Path:
        """Train up to `cfg.train.steps`; returns the path of the last checkpoint. Rank 0 shows a
        progress bar (step, time left) with the last logged loss and samples/s unless
        `progress` is False."""
        tc = self.cfg.train
        self.model.train()
        names = self.loss_columns[1:-1]  # the logged terms, total first
        losses, tic = [], time.perf_counter()
        bar = tqdm(total=tc.steps, initial=min(self.step, tc.steps), desc=self.cfg.stage, unit="step",
                   disable=not (progress and self.dist.is_main), mininterval=2.0)
        for batch in self._loader():
            if self.step >= tc.steps:
                break
            terms = self._loss(batch)
            loss = terms["total"]
            for group in self.optimizer.param_groups:
                group["lr"] = learning_rate(tc, self.step)
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if tc.grad_clip > 0:
                nn.utils.clip_grad_norm_(self.trainable, tc.grad_clip)
            self.optimizer.step()
            self.ema.update_parameters(self.model)
            self.step += 1
            bar.update(1)
            losses.append(torch.stack([terms[name].detach() for name in names]).tolist())
            if self.step % tc.log_every == 0 or self.step == tc.steps:
                means = self._mean_over_ranks(np.mean(losses, axis=0))
                rate = len(losses) * tc.batch_size * self.dist.world / (time.perf_counter() - tic)
                if self.dist.is_main:
                    row = {"step": self.step, **{n: f"{m:.6f}" for n, m in zip(names, means)},
                           "samples_per_s": f"{rate:.1f}"}
                    _append_loss(self.out, self.loss_columns, row)
                    bar.set_postfix_str(f"loss {means[0]:.4f}, {rate:.1f} samples/s", refresh=False)
                losses, tic = [], time.perf_counter()
            if self.step % tc.save_every == 0:
                self.save()
                tic = time.perf_counter()  # keep checkpoint writing out of the throughput
        bar.close()
        if self.step % tc.save_every != 0:
            self.save()
        if self.dist.world > 1:
            dist.barrier()
        return self.out / "last.pt"


def train(cfg: RunConfig, data: Path, out: Path, **kwargs) -> Path:
    """Build a `Trainer` and run it (see `Trainer` for the keyword arguments)."""
    return Trainer(cfg, data, out, **kwargs).run()
