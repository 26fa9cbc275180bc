"""What the training loops share: the learning-rate schedule and the EMA of the weights."""

from __future__ import annotations

import math

import torch

from model.core.config import TrainConfig


def learning_rate(tc: TrainConfig, step: int) -> float:
    """The learning rate of optimisation step `step` (0-based) under `tc.lr_schedule`."""
    if tc.lr_schedule == "constant":
        return tc.lr
    if tc.lr_schedule != "cosine":
        raise ValueError(f"unknown lr_schedule {tc.lr_schedule!r} (expected 'constant' or 'cosine')")
    if step < tc.warmup_steps:
        return tc.lr * (step + 1) / tc.warmup_steps
    progress = (step - tc.warmup_steps) / max(1, tc.steps - tc.warmup_steps)
    return tc.lr * 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress)))


def ema_update(decay: float):
    """AveragedModel `avg_fn` for an EMA whose decay warms up as min(decay, (1 + n) / (10 + n)),
    so early checkpoints are not dominated by the initial weights. lerp leaves parameters that
    did not change (a frozen base) bit-identical."""

    def avg_fn(averaged: torch.Tensor, current: torch.Tensor, num_averaged: torch.Tensor) -> torch.Tensor:
        if not averaged.is_floating_point():  # e.g. batch norm's step counter
            return current
        n = float(num_averaged)
        return torch.lerp(averaged, current, 1.0 - min(decay, (1.0 + n) / (10.0 + n)))

    return avg_fn
