"""Checkpoint files: weights, EMA weights, optimiser state and the resolved config JSON.

A checkpoint is read with torch's weights-only unpickler: what the project writes is tensors,
dicts, lists, numbers and strings, and a file that asks for anything else (a pickled object
whose reconstruction would run code) is refused before any of it is built.
"""

from __future__ import annotations

import pickle
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from contract.atomic import atomic_write
from model.core.config import RunConfig

FORMAT_VERSION = 1
# What `load_checkpoint` requires of each kind (the "kind" key; a stage model's checkpoint has none).
KEYS: dict[str, dict[str, type]] = {
    "model": {"config": dict, "step": int, "model": dict, "ema": dict, "x0_mean": torch.Tensor,
              "x0_std": torch.Tensor},
    "evaluator": {"config": dict, "step": int, "model": dict, "ema": dict},
}
KIND_NAMES = {"model": "model", "evaluator": "text-motion evaluator"}
_GLOBAL = re.compile(r"GLOBAL (\S+)")


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write atomically (temporary name, then rename)."""
    atomic_write(Path(path), lambda handle: torch.save({"format_version": FORMAT_VERSION, **payload}, handle))


def _unpickling_failure(path: Path, error: pickle.UnpicklingError) -> str:
    """One line for a file torch's weights-only unpickler refused (its own message spans lines)."""
    refused = _GLOBAL.search(str(error))
    if refused is None:
        return f"{path}: not a model checkpoint (its pickle does not read as tensors and plain data)"
    return (f"{path}: refused: it asks for {refused.group(1)}, which a checkpoint of this project never holds "
            "(tensors, dicts, lists, numbers and strings only); a file from someone else may run code this way. "
            "A checkpoint of an older version that pickled other objects must be retrained")


def load_checkpoint(path: Path, kind: str = "model", mmap: bool = False) -> dict[str, Any]:
    """Read a checkpoint written by `save_checkpoint` (weights only, see the module docstring).

    Args:
        path: the file.
        kind: "model" (a stage of `model.stages.registry`) or "evaluator"; the keys of `KEYS[kind]` must
            be there with their types.
        mmap: map the tensors' storage instead of reading it (for a look at the config).

    Raises:
        FileNotFoundError: no such file.
        ValueError: one line naming the file when it is not a checkpoint of `kind` or was refused.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: checkpoint not found")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True, mmap=mmap)
    except pickle.UnpicklingError as error:
        raise ValueError(_unpickling_failure(path, error)) from None
    except (OSError, RuntimeError, EOFError, ValueError) as error:
        reason = str(error).splitlines()[0] if str(error) else ""
        raise ValueError(f"{path}: not a model checkpoint ({type(error).__name__}: {reason})") from None
    if not isinstance(data, dict) or data.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: not a model checkpoint of format {FORMAT_VERSION}")
    if data.get("kind", "model") != kind:
        raise ValueError(f"{path}: not a {KIND_NAMES[kind]} checkpoint")
    bad = [name for name, type_ in KEYS[kind].items() if not isinstance(data.get(name), type_)]
    if bad:
        raise ValueError(f"{path}: not a {KIND_NAMES[kind]} checkpoint: {', '.join(bad)} missing or of the wrong type")
    return data


def run_config(path: Path, data: dict[str, Any]) -> RunConfig:
    """The `RunConfig` of checkpoint `data` read from `path`; ValueError naming the file when it
    does not parse."""
    try:
        return RunConfig.from_dict(data["config"])
    except (TypeError, ValueError) as error:
        raise ValueError(f"{path}: its config is not a run config ({error})") from None


def stage_config(path: Path, data: dict[str, Any], stages: tuple[str, ...] | None = None) -> RunConfig:
    """`run_config`, which must be of one of `stages` (None: any); ValueError naming the file."""
    cfg = run_config(path, data)
    if stages is not None and cfg.stage not in stages:
        raise ValueError(f"{path}: a {cfg.stage} checkpoint, expected {' or '.join(stages)}")
    return cfg


def checkpoint_config(path: Path, stages: tuple[str, ...] | None = None) -> RunConfig:
    """The config a checkpoint was trained with (its weights are mapped, not read); ValueError
    naming the file when it is no checkpoint or (with `stages`) one of another stage."""
    return stage_config(path, load_checkpoint(path, mmap=True), stages)


@dataclass
class TrainedModel:
    """A model rebuilt from a checkpoint with the normalisation it was trained with."""

    model: nn.Module
    config: RunConfig
    mean: torch.Tensor
    std: torch.Tensor
    step: int
