"""Checkpoint files: weights, EMA weights, optimiser state and the resolved config JSON."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from model.config import RunConfig
from model.nav import build_nav_model

FORMAT_VERSION = 1


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write atomically (temporary name, then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format_version": FORMAT_VERSION, **payload}, tmp)
    tmp.replace(path)


def load_checkpoint(path: Path) -> dict[str, Any]:
    """Read a checkpoint written by `save_checkpoint`; raises naming the file if it is not one."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    data = torch.load(path, map_location="cpu", weights_only=False)
    if not isinstance(data, dict) or data.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: not a model checkpoint of format {FORMAT_VERSION}")
    return data


@dataclass
class TrainedModel:
    """A model rebuilt from a checkpoint with the normalisation it was trained with."""

    model: nn.Module
    config: RunConfig
    root_mean: torch.Tensor
    root_std: torch.Tensor
    step: int


def model_from_checkpoint(path: Path, ema: bool = True) -> TrainedModel:
    """Rebuild the model from the checkpoint's config and load its (EMA) weights, in eval mode."""
    data = load_checkpoint(path)
    cfg = RunConfig.from_dict(data["config"])
    model = build_nav_model(cfg, data["root_mean"], data["root_std"])
    model.load_state_dict(data["ema" if ema else "model"])
    return TrainedModel(model.eval(), cfg, data["root_mean"], data["root_std"], int(data["step"]))
