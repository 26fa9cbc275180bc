"""Seating models of a 3D-FUTURE folder, selected by their `model_info.json` category.

Reads labels with `loco3dfront.model_info.ModelInfo` and meshes with `loco3dfront.meshes.load_obj`
(the same readers the room builds use), then makes each mesh watertight and grids its SDF.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import trimesh

from loco3dfront.meshes import RAW_MODEL_NAME, MeshLoadError, load_obj
from loco3dfront.model_info import ModelInfo
from sampaug.sdf import ChairSDF, compute_chair_sdf
from sampaug.watertight import ChairRejected, make_watertight

SDF_PADDING = 0.1  # metres around a chair's bounds that its SDF grid covers

# 3D-FUTURE categories one can sit on upright (matched case-insensitively).
SEATING_CATEGORIES: tuple[str, ...] = (
    "Dining Chair",
    "Lounge Chair / Cafe Chair / Office Chair",
    "Lounge Chair / Book-chair / Computer Chair",
    "Dressing Chair",
    "Classic Chinese Chair",
    "Barstool",
    "Folding chair",
    "Armchair",
    "Three-Seat / Multi-seat Sofa",
    "Three-Seat / Multi-person sofa",
    "Two-seat Sofa",
    "Loveseat Sofa",
    "Footstool / Sofastool / Bed End Stool / Stool",
    "Pier/Stool",
)


@dataclass(frozen=True)
class ChairModel:
    """One selected 3D-FUTURE model."""

    model_id: str
    category: str
    super_category: str | None
    obj_path: Path


@dataclass(frozen=True)
class LoadedChair:
    """A chair ready for fitting: its watertight model-space mesh and SDF grid."""

    model: ChairModel
    mesh: trimesh.Trimesh
    sdf: ChairSDF


def select_chairs(future_dir: str | Path, categories: tuple[str, ...] = SEATING_CATEGORIES) -> list[ChairModel]:
    """Models of `future_dir` whose category is in `categories` (case-insensitive), sorted by id.

    A listed model whose mesh file is missing is still selected: loading it raises
    `ChairRejected` with that reason, so builds report it instead of dropping it.

    Raises:
        loco3dfront.model_info.ModelInfoError: `model_info.json` is missing or malformed.
    """
    future_dir = Path(future_dir)
    wanted = {c.lower() for c in categories}
    return [
        ChairModel(model_id, entry.category, entry.super_category, future_dir / model_id / RAW_MODEL_NAME)
        for model_id, entry in sorted(ModelInfo.for_future_dir(future_dir).entries.items())
        if entry.category is not None and entry.category.lower() in wanted
    ]


def load_watertight(chair: ChairModel) -> trimesh.Trimesh:
    """The chair's mesh, made watertight.

    Raises:
        ChairRejected: the mesh is missing, does not parse or cannot be made watertight (names
            the file).
    """
    if not chair.obj_path.is_file():
        raise ChairRejected(chair.obj_path, "listed in model_info.json but the mesh file is missing")
    try:
        raw = load_obj(chair.obj_path)
    except MeshLoadError as error:
        raise ChairRejected(chair.obj_path, error.reason) from error
    return make_watertight(raw, chair.obj_path)


def load_chair(chair: ChairModel, resolution: int = 64, padding: float = SDF_PADDING) -> LoadedChair:
    """Load, repair and grid one chair (raises ChairRejected like `load_watertight`)."""
    mesh = load_watertight(chair)
    return LoadedChair(chair, mesh, compute_chair_sdf(mesh, chair.model_id, resolution, padding))
