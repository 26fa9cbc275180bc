"""Lazy, cached loading of 3D-FUTURE model meshes (`<future_dir>/<model_id>/raw_model.obj`)."""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

import numpy as np
import trimesh

RAW_MODEL_NAME = "raw_model.obj"


class MeshLoadError(ValueError):
    """A model mesh is missing or does not parse; the message names the file and the reason."""

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = Path(path)
        self.reason = reason


def load_obj(path: Path) -> trimesh.Trimesh:
    """Read one OBJ as a single triangle mesh (model space, unprocessed).

    Raises MeshLoadError when the file is missing, does not parse, has a face index out of
    range, has no faces, or has non-finite vertices.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshLoadError(path, "file not found")
    try:
        mesh = trimesh.load(path, file_type="obj", force="mesh", process=False, skip_materials=True)
    except IndexError as error:
        raise MeshLoadError(path, f"face index out of range ({error})") from error
    except Exception as error:  # trimesh raises many types on malformed text
        raise MeshLoadError(path, f"does not parse as OBJ ({type(error).__name__}: {error})") from error
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshLoadError(path, "no triangle faces")
    if not np.isfinite(mesh.vertices).all():
        raise MeshLoadError(path, "non-finite vertex coordinates")
    return mesh


class MeshLibrary:
    """Model-space meshes of one `3D-FUTURE-model/` folder, loaded on first use and cached.

    Args:
        future_dir: the `3D-FUTURE-model` folder.
        max_cached: how many models stay in memory (least recently used are dropped).
    """

    def __init__(self, future_dir: Path, max_cached: int = 1024) -> None:
        self.future_dir = Path(future_dir)
        self.max_cached = max_cached
        self._cache: OrderedDict[str, trimesh.Trimesh] = OrderedDict()
        self.loads = 0

    def path(self, model_id: str) -> Path:
        """Where the model of `model_id` lives."""
        return self.future_dir / model_id / RAW_MODEL_NAME

    def has_model(self, model_id: str) -> bool:
        """Whether the model's OBJ file exists (it is not parsed)."""
        return self.path(model_id).is_file()

    def model(self, model_id: str) -> trimesh.Trimesh:
        """The model-space mesh of `model_id` (shared: do not modify it); raises MeshLoadError."""
        mesh = self._cache.get(model_id)
        if mesh is not None:
            self._cache.move_to_end(model_id)
            return mesh
        mesh = load_obj(self.path(model_id))
        self.loads += 1
        self._cache[model_id] = mesh
        if len(self._cache) > self.max_cached:
            self._cache.popitem(last=False)
        return mesh
