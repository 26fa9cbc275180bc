"""Checkpoint files: weights, EMA weights, optimiser state and the resolved config JSON."""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from contract.atomic import atomic_write
from model.config import RunConfig
from model.stages import build_model

FORMAT_VERSION = 1


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write atomically (temporary name, then rename)."""
    atomic_write(Path(path), lambda handle: torch.save({"format_version": FORMAT_VERSION, **payload}, handle))


def load_checkpoint(path: Path) -> dict[str, Any]:
    """Read a checkpoint written by `save_checkpoint`; raises naming the file if it is not one."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    try:
        data = torch.load(path, map_location="cpu", weights_only=False)
    except (OSError, RuntimeError, EOFError, ValueError, pickle.UnpicklingError) as error:
        raise ValueError(f"{path}: not a model checkpoint ({type(error).__name__}: {error})") from None
    if not isinstance(data, dict) or data.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: not a model checkpoint of format {FORMAT_VERSION}")
    return data


def checkpoint_config(path: Path, stages: tuple[str, ...] | None = None) -> RunConfig:
    """The config a checkpoint was trained with; ValueError naming the file when it is no
    checkpoint or (with `stages`) one of another stage."""
    cfg = RunConfig.from_dict(load_checkpoint(path)["config"])
    if stages is not None and cfg.stage not in stages:
        raise ValueError(f"{path}: a {cfg.stage} checkpoint, expected {' or '.join(stages)}")
    return cfg


@dataclass
class TrainedModel:
    """A model rebuilt from a checkpoint with the normalisation it was trained with."""

    model: nn.Module
    config: RunConfig
    mean: torch.Tensor
    std: torch.Tensor
    step: int


def model_from_checkpoint(path: Path, ema: bool = True) -> TrainedModel:
    """Rebuild the model from the checkpoint's config and load its (EMA) weights, in eval mode."""
    data = load_checkpoint(path)
    cfg = RunConfig.from_dict(data["config"])
    model = build_model(cfg, data["x0_mean"], data["x0_std"])
    model.load_state_dict(data["ema" if ema else "model"])
    return TrainedModel(model.eval(), cfg, data["x0_mean"], data["x0_std"], int(data["step"]))
