"""A trained stage rebuilt from its checkpoint: the model of its config (`model.stages.registry`), its
(EMA) weights and normalisation, read once."""

from __future__ import annotations

from pathlib import Path

from model.core.checkpoint import TrainedModel, load_checkpoint, stage_config
from model.stages.registry import build_model


def model_from_checkpoint(path: Path, stages: tuple[str, ...] | None = None, ema: bool = True) -> TrainedModel:
    """Rebuild the model from the checkpoint's config and load its (EMA) weights, in eval mode;
    ValueError naming the file when it is no checkpoint or (with `stages`) one of another stage."""
    data = load_checkpoint(path)
    cfg = stage_config(path, data, stages)
    model = build_model(cfg, data["x0_mean"], data["x0_std"])
    model.load_state_dict(data["ema" if ema else "model"])
    return TrainedModel(model.eval(), cfg, data["x0_mean"], data["x0_std"], int(data["step"]))
