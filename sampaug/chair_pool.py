"""The chairs of a build: seating entries of `model_info.json`, checked once, loaded per worker.

Stage `chairs` turns every seating model into a row (or a reject with its reason); the
interaction stage then draws from the accepted chairs of its split and loads them through a
per-process cache (watertight mesh + exact distance grid, about 1 MiB a chair at 64^3), so a
worker pays for each chair's load once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import trimesh

from sampaug.chair_source import SDF_PADDING, ChairModel, load_watertight, select_chairs
from sampaug.sdf import ChairSDF, DistanceGrid, distance_grid


@lru_cache(maxsize=None)
def _models_by_id(future_dir: str, categories: tuple[str, ...]) -> dict[str, ChairModel]:
    return {m.model_id: m for m in select_chairs(future_dir, categories)}


@dataclass(frozen=True)
class PooledChair:
    """A chair as a worker keeps it: its watertight mesh and exact distance grid; `sdf` (the
    float32 grid with its gradient that fitting samples, 4 MiB at 64^3) is made again on each
    use (about 10 ms), the same values as `load_chair`'s, so that a worker holding every chair
    of its split stays small."""

    model: ChairModel
    mesh: trimesh.Trimesh
    grid: DistanceGrid

    @property
    def sdf(self) -> ChairSDF:
        return self.grid.sdf(self.model.model_id)


@lru_cache(maxsize=256)
def cached_chair(future_dir: str, model_id: str, categories: tuple[str, ...], resolution: int) -> PooledChair:
    """One model loaded as `load_chair` loads it, cached per process (raises ChairRejected like
    `load_chair`)."""
    model = _models_by_id(future_dir, categories)[model_id]
    mesh = load_watertight(model)
    return PooledChair(model, mesh, distance_grid(mesh, resolution, SDF_PADDING))


def chair_row(model: ChairModel, split: str) -> dict:
    """The `chairs` row of a model that loads, watertight (raises ChairRejected otherwise)."""
    mesh = load_watertight(model)
    return {
        "model_id": model.model_id, "split": split, "category": model.category,
        "super_category": model.super_category or "", "repair": mesh.metadata.get("watertight_repair", "none"),
        "num_faces": int(len(mesh.faces)), "volume_m3": float(mesh.volume),
        "bounds": np.asarray(mesh.bounds, dtype=np.float64).ravel(),
    }
