"""Reloading a sample's chair exactly as the build placed it (for the model, checks, drawings)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from loco3dfront.meshes import RAW_MODEL_NAME, load_obj


def placed_chair(future_dir: str | Path, model_id: str, object_to_world: np.ndarray) -> trimesh.Trimesh:
    """`<future_dir>/<model_id>/raw_model.obj` mapped by a row's `object_to_world` (16 values or
    4 x 4) into the sample's world frame."""
    mesh = load_obj(Path(future_dir) / model_id / RAW_MODEL_NAME)
    return mesh.apply_transform(np.asarray(object_to_world, dtype=np.float64).reshape(4, 4))
