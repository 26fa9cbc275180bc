"""The chairs of a build: seating entries of `model_info.json`, checked once, loaded per worker.

Stage `chairs` turns every seating model into a row (or a reject with its reason); the
interaction stage then draws from the accepted chairs of its split and loads them through a
per-process cache (watertight mesh + SDF grid), so a worker pays for each chair once.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from sampaug.chair_source import ChairModel, LoadedChair, load_chair, load_watertight, select_chairs


@lru_cache(maxsize=None)
def _models_by_id(future_dir: str, categories: tuple[str, ...]) -> dict[str, ChairModel]:
    return {m.model_id: m for m in select_chairs(future_dir, categories)}


@lru_cache(maxsize=256)
def cached_chair(future_dir: str, model_id: str, categories: tuple[str, ...], resolution: int) -> LoadedChair:
    """`load_chair` of one model, cached per process (raises ChairRejected like `load_chair`)."""
    return load_chair(_models_by_id(future_dir, categories)[model_id], resolution)


def chair_row(model: ChairModel, split: str) -> dict:
    """The `chairs` row of a model that loads, watertight (raises ChairRejected otherwise)."""
    mesh = load_watertight(model)
    return {
        "model_id": model.model_id, "split": split, "category": model.category,
        "super_category": model.super_category or "", "repair": mesh.metadata.get("watertight_repair", "none"),
        "num_faces": int(len(mesh.faces)), "volume_m3": float(mesh.volume),
        "bounds": np.asarray(mesh.bounds, dtype=np.float64).ravel(),
    }
