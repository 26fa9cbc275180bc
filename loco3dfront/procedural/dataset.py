"""Writing procedural houses in the real 3D-FRONT / 3D-FUTURE layout.

`<out>/3D-FRONT/<house uid>.json`, `<out>/3D-FUTURE-model/<model_id>/raw_model.obj`,
`<out>/3D-FUTURE-model/model_info.json`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from loco3dfront.meshes import RAW_MODEL_NAME
from loco3dfront.procedural.config import ProceduralConfig
from loco3dfront.procedural.houses import HouseSpec, generate_house
from loco3dfront.procedural.layout import opening_quad, rect_triangles, wall_quads
from loco3dfront.procedural.models import CatalogModel, build_catalog

FRONT_DIR = "3D-FRONT"
FUTURE_DIR = "3D-FUTURE-model"


@dataclass(frozen=True)
class DatasetSummary:
    """What `generate_dataset` wrote."""

    front_dir: str
    future_dir: str
    houses: int
    rooms: int
    furniture: int
    models: int


def write_models(catalog: dict[str, list[CatalogModel]], future_dir: Path) -> None:
    """Every catalog model as `<model_id>/raw_model.obj`, plus `model_info.json`."""
    info = []
    for models in catalog.values():
        for model in models:
            folder = future_dir / model.model_id
            folder.mkdir(parents=True, exist_ok=True)
            model.mesh.export(folder / RAW_MODEL_NAME, file_type="obj", include_normals=False, include_texture=False)
            info.append({
                "model_id": model.model_id, "super-category": model.labels.super_category,
                "category": model.labels.category, "style": "Modern", "theme": None, "material": None,
            })
    (future_dir / "model_info.json").write_text(json.dumps(info, indent=1), encoding="utf-8")


def _mesh_entry(uid: str, mesh_type: str, vertices: np.ndarray, faces: np.ndarray) -> dict[str, Any]:
    return {
        "uid": uid, "jid": "", "type": mesh_type,
        "xyz": np.round(vertices, 6).reshape(-1).tolist(),
        "normal": [], "uv": [],
        "faces": faces.reshape(-1).tolist(),
    }


def _child(ref: str, instance_id: str, pos: Any = (0, 0, 0), rot: Any = (0, 0, 0, 1), scale: Any = (1, 1, 1)) -> dict[str, Any]:
    return {"ref": ref, "instanceid": instance_id, "pos": list(pos), "rot": list(rot), "scale": list(scale)}


def house_json(house: HouseSpec) -> dict[str, Any]:
    """The house in the 3D-FRONT schema."""
    furniture: dict[str, dict[str, Any]] = {}
    meshes: list[dict[str, Any]] = []
    rooms = []
    written_openings: set[str] = set()
    for r, room in enumerate(house.rooms):
        children = []

        def add_mesh(uid: str, mesh_type: str, geometry: tuple[np.ndarray, np.ndarray]) -> None:
            meshes.append(_mesh_entry(uid, mesh_type, *geometry))
            children.append(_child(uid, f"{mesh_type}/{uid}"))

        add_mesh(f"{r}/floor", "Floor", rect_triangles(room.plan.rects, 0.0))
        ceiling = rect_triangles(room.plan.rects, house.ceiling_height)
        add_mesh(f"{r}/ceiling", "Ceiling", (ceiling[0], ceiling[1][:, ::-1]))
        for w, wall in enumerate(wall_quads(room.polygon, room.plan.openings, house.ceiling_height)):
            add_mesh(f"{r}/wall/{w}", "WallInner", wall)
        for opening in room.plan.openings:
            if opening.uid in written_openings:  # a door shared by two rooms is one mesh entry
                children.append(_child(opening.uid, f"{opening.type}/{opening.uid}"))
                continue
            written_openings.add(opening.uid)
            add_mesh(opening.uid, opening.type, opening_quad(opening))
        for k, item in enumerate(room.furniture):
            uid = f"{item.model.model_id}/model"
            furniture.setdefault(uid, {
                "uid": uid, "jid": item.model.model_id, "valid": True,
                "title": item.model.labels.category, "category": item.model.labels.category,
                "size": np.round(item.model.extents, 6).tolist(),
            })
            children.append(_child(uid, f"furniture/{r}/{k}", item.pos, item.rot, item.scale))
        rooms.append({
            "type": room.room_type, "instanceid": room.instance_id, "size": round(room.polygon.area, 4),
            "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1], "children": children, "empty": 0,
        })
    return {"uid": house.uid, "jobid": "", "furniture": list(furniture.values()), "mesh": meshes, "scene": {"room": rooms}}


def write_house(house: HouseSpec, front_dir: Path) -> Path:
    """Write `<front_dir>/<uid>.json`; returns its path."""
    front_dir.mkdir(parents=True, exist_ok=True)
    path = front_dir / f"{house.uid}.json"
    path.write_text(json.dumps(house_json(house), separators=(",", ":")), encoding="utf-8")
    return path


def generate_dataset(out_dir: Path, houses: int, seed: int, config: ProceduralConfig = ProceduralConfig()) -> DatasetSummary:
    """Build the model catalog and `houses` houses under `out_dir` (deterministic per seed)."""
    out_dir = Path(out_dir)
    front_dir, future_dir = out_dir / FRONT_DIR, out_dir / FUTURE_DIR
    future_dir.mkdir(parents=True, exist_ok=True)
    catalog = build_catalog(seed, config.variants_per_kind)
    write_models(catalog, future_dir)
    rooms = furniture = 0
    for index in range(houses):
        house = generate_house(seed, index, catalog, config)
        write_house(house, front_dir)
        rooms += len(house.rooms)
        furniture += sum(len(room.furniture) for room in house.rooms)
    summary = DatasetSummary(str(front_dir), str(future_dir), houses, rooms, furniture, sum(map(len, catalog.values())))
    counts = {k: v for k, v in asdict(summary).items() if not k.endswith("_dir")}  # no paths: same seed, same bytes
    (out_dir / "procedural_summary.json").write_text(json.dumps({"seed": seed, **counts}, indent=1), encoding="utf-8")
    return summary
