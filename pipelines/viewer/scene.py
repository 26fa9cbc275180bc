"""What the viewer shows: motions in the world frame of their room (or chair), with titles.

Sources: a Loco-3D-FRONT pair or SAMP augmentation sample of a data root, a row of a model
samples Parquet (`contract.tables` NAV_SAMPLES / BODY_SAMPLES / INTERACTION_SAMPLES), or a
`generate` output folder (`motion.npy` + `report.json`). Data is read through the contract and
the project's readers only.
"""

from __future__ import annotations

from collections.abc import Sequence

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import shapely
import trimesh

from contract.dataset import BuiltDataset, dataset_dir, open_dataset
from contract.errors import DatasetError
from contract.parquet import read_table_file
from contract.schema import META_TABLE, TableSchema
from contract.tables import DATASETS, LOCO3DFRONT, MODEL, NAV_SAMPLES, SAMPAUG
from loco3dfront.inspect import find_room
from loco3dfront.scene import Room
from motion.geometry import transform_points
from motion.skeleton import NUM_JOINTS
from sampaug.objects import placed_chair

GRAY, FLOOR, HIGHLIGHT = (200, 200, 200), (228, 222, 208), (60, 170, 90)
# Muted furniture colours by 3D-FUTURE super-category (others grey).
COLOURS = {"Chair": (176, 132, 96), "Sofa": (130, 150, 180), "Table": (160, 120, 90), "Bed": (170, 160, 200),
           "Cabinet/Shelf/Desk": (150, 140, 120), "Pier/Stool": (190, 150, 110), "Others": (170, 165, 155)}
MOTION_FILE, REPORT_FILE = "motion.npy", "report.json"


class ViewerInputError(ValueError):
    """A source the viewer cannot show; the message names the file or option and the reason."""


@dataclass(frozen=True, eq=False)
class Surroundings:
    """Meshes around a motion (room floor and furniture, or a chair), world frame; `key` names it,
    so panels of the same room share one copy in the page."""

    key: str
    meshes: trimesh.Scene
    floor_y: float


@dataclass(frozen=True, eq=False)
class Panel:
    """One motion of the page: `joints` (N, 22, 3) world frame at `fps`, with a title and text."""

    title: str
    text: str
    joints: np.ndarray
    fps: float
    surroundings: Surroundings | None
    sample_id: str = ""


def _coloured(mesh: trimesh.Trimesh, colour: tuple[int, int, int]) -> trimesh.Trimesh:
    mesh = mesh.copy()
    mesh.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
        baseColorFactor=[*colour, 255], metallicFactor=0.0, roughnessFactor=0.9))
    return mesh


def floor_mesh(room: Room) -> trimesh.Trimesh:
    """The room's floor polygon, triangulated, at its floor height (normals up)."""
    triangles = shapely.get_parts(shapely.constrained_delaunay_triangles(room.floor))
    corners = np.stack([np.asarray(t.exterior.coords)[:3] for t in triangles])  # (T, 3, 2) x, z
    vertices = np.concatenate([corners[..., :1], np.full(corners.shape[:2] + (1,), room.floor_height),
                               corners[..., 1:]], axis=-1).reshape(-1, 3)
    faces = np.arange(len(vertices)).reshape(-1, 3)
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    flip = mesh.face_normals[:, 1] < 0
    mesh.faces[flip] = mesh.faces[flip][:, ::-1]
    return mesh


def room_surroundings(room: Room, highlight: str | Sequence[str] | None = None) -> Surroundings:
    """The room's floor and furniture (the instance `highlight`, or each of several, in green).
    Hanging lamps are left out: they hide the body from above."""
    highlighted = {highlight} if isinstance(highlight, str) else set(highlight or ())
    scene = trimesh.Scene()
    scene.add_geometry(_coloured(floor_mesh(room), FLOOR), geom_name="floor")
    for item in room.furniture:
        if item.is_obstacle and not item.blocks_walking:
            continue
        colour = HIGHLIGHT if item.instance_id in highlighted else COLOURS.get(item.super_category, GRAY)
        scene.add_geometry(_coloured(item.mesh(), colour), geom_name=f"{item.instance_id or item.model_id}")
    return Surroundings(f"{room.room_id}{'#M' if room.mirrored else ''}", scene, room.floor_height)


def chair_surroundings(future_dir: Path, model_id: str, object_to_world: np.ndarray) -> Surroundings:
    """One placed chair on the floor y = 0 (a SAMP augmentation sample's world frame)."""
    scene = trimesh.Scene()
    scene.add_geometry(_coloured(placed_chair(future_dir, model_id, object_to_world), COLOURS["Chair"]),
                       geom_name=model_id)
    matrix = np.asarray(object_to_world, dtype=np.float64).reshape(4, 4)
    return Surroundings(f"{model_id}@{matrix.round(6).tobytes().hex()[:16]}", scene, 0.0)


def source_folder(built: BuiltDataset, key: str, data: Path) -> Path:
    """A source folder the build recorded (`manifest.extra[key]`), as written or, when the build
    ran elsewhere, under the data root's `sources/`."""
    try:
        return built.source_folder(key, data)
    except DatasetError as error:
        raise ViewerInputError(str(error)) from None


def _built(data: Path, name: str) -> BuiltDataset | None:
    try:
        return open_dataset(dataset_dir(data, name), name)
    except DatasetError:
        return None


def _pair_room(built: BuiltDataset, data: Path, pair: dict[str, Any]) -> Surroundings:
    room_row = built.row("rooms", room_id=pair["room_id"], mirrored=pair["mirrored"])
    front, future = source_folder(built, "front", data), source_folder(built, "future", data)
    room, _ = find_room(front / room_row["house_path"], future, pair["room_id"], pair["mirrored"])
    return room_surroundings(room)


def _dataset_row(data: Path, sample_id: str) -> tuple[BuiltDataset, str, dict[str, Any]]:
    """(dataset, table, row) of `sample_id` in DATA's Loco-3D-FRONT pairs or SAMP interactions."""
    found = []
    for name, table in ((LOCO3DFRONT, "pairs"), (SAMPAUG, "interactions")):
        built = _built(data, name)
        if built is None:
            continue
        found.append(name)
        try:
            return built, table, built.row(table, sample_id=sample_id)
        except KeyError:
            pass
    if not found:
        raise ViewerInputError(f"--data {data}: holds neither {LOCO3DFRONT}/ nor {SAMPAUG}/ (a built dataset)")
    raise ViewerInputError(f"--sample-id {sample_id}: no such row in {' or '.join(f'{data}/{n}' for n in found)}")


def _row_surroundings(built: BuiltDataset, data: Path, row: dict[str, Any], model_id: str | None = None,
                      object_to_world: np.ndarray | None = None) -> Surroundings:
    if built.name == LOCO3DFRONT:
        return _pair_room(built, data, row)
    matrix = row["object_to_world"] if object_to_world is None else object_to_world
    return chair_surroundings(source_folder(built, "future", data), model_id or row["model_id"], matrix)


def dataset_panel(data: Path, sample_id: str, title: str = "ground truth") -> Panel:
    """A Loco-3D-FRONT pair in its room or a SAMP augmentation sample with its chair."""
    built, table, row = _dataset_row(data, sample_id)
    joints = built.schema(table).array(row, "joints_world")
    return Panel(title, (row["texts"] or [""])[0], joints, float(row["fps"]),
                 _row_surroundings(built, data, row), sample_id)


def samples_table(path: Path) -> str:
    """The model samples table a Parquet file holds (from its schema metadata)."""
    try:
        name = (pq.read_schema(path).metadata or {}).get(META_TABLE, b"").decode()
    except (OSError, ValueError) as error:
        raise ViewerInputError(f"{path}: cannot open Parquet file ({error})") from None
    names = [t.name for t in DATASETS[MODEL].tables]
    if name not in names:
        raise ViewerInputError(f"{path}: table {name or 'none'!r}, expected a samples table ({', '.join(names)})")
    return name


def samples_row(path: Path, row: int | None, sample_id: str | None) -> tuple[TableSchema, dict[str, Any]]:
    """The table and row `row` (default 0; or the row of `sample_id`) of a samples Parquet."""
    schema = DATASETS[MODEL].table(samples_table(path))
    table = read_table_file(path, schema)
    if sample_id is not None:
        matches = [i for i, s in enumerate(table.column("sample_id").to_pylist()) if s == sample_id]
        if not matches:
            raise ViewerInputError(f"{path}: no row with sample_id {sample_id!r}")
        row = matches[0]
    row = 0 if row is None else row
    if not 0 <= row < table.num_rows:
        raise ViewerInputError(f"--row {row}: {path} has {table.num_rows} rows")
    return schema, table.slice(row, 1).to_pylist()[0]


def samples_panel(path: Path, schema: TableSchema, row: dict[str, Any], data: Path | None,
                  fps: float = 20.0) -> Panel:
    """A samples row (from `samples_row`) in the world frame, in its room or with its chair when
    `data` holds the row it answers; navigation samples show the pelvis only."""
    title = f"{Path(path).parent.name} ({schema.name})"
    answered = _dataset_row(data, row["sample_id"]) if data is not None else None
    if schema is NAV_SAMPLES:
        if answered is None:
            raise ViewerInputError(f"{path}: navigation samples are in the canonical frame; pass --data DATA "
                                   "to place them by their pairs' canonical_to_world")
        built, table, source = answered
        pelvis = transform_points(built.schema(table).array(source, "canonical_to_world"),
                                  schema.array(row, "root")[:, :3])
        joints = np.repeat(pelvis[:, None, :], NUM_JOINTS, axis=1).astype(np.float32)
    else:
        joints = schema.array(row, "joints_world")
    surroundings = None
    if answered is not None:
        built, _, source = answered
        chair = (row.get("model_id"), schema.array(row, "object_to_world")) if "model_id" in row else (None, None)
        surroundings = _row_surroundings(built, data, source, *chair)
    return Panel(title, row["text"], joints, fps, surroundings, row["sample_id"])


def _report_path(report: dict[str, Any], folder: Path, *keys: str) -> Path | None:
    value = next((report[k] for k in keys if report.get(k)), None)
    if value is None:
        return None
    path = Path(value)
    return path if path.is_absolute() or path.exists() else folder / path


def generate_panel(folder: Path) -> Panel:
    """The motion of a `generate` output folder, in the room its report names (`inputs.front`,
    `future`, `room`; the seat `chair` highlighted), without a room when `report.json` or those
    inputs are missing."""
    folder = Path(folder)
    motion = folder / MOTION_FILE
    if not motion.is_file():
        raise ViewerInputError(f"{folder}: no {MOTION_FILE} (a `generate` output folder holds it)")
    try:
        joints = np.load(motion, allow_pickle=False)  # a pickled array could run code
    except (OSError, ValueError, EOFError) as error:
        raise ViewerInputError(f"{motion}: not a joints .npy ({error})") from None
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3) or not np.issubdtype(joints.dtype, np.number):
        raise ViewerInputError(f"{motion}: {joints.dtype} {joints.shape}, expected (N, {NUM_JOINTS}, 3) joints")
    report_file = folder / REPORT_FILE
    try:
        report = json.loads(report_file.read_text()) if report_file.is_file() else {}
    except json.JSONDecodeError as error:
        raise ViewerInputError(f"{report_file}: not JSON ({error})") from None
    inputs = report.get("inputs", {}) if isinstance(report, dict) else None
    if not isinstance(inputs, dict):
        raise ViewerInputError(f"{report_file}: not a report of `generate` (no inputs object)")
    text = " / ".join(str(inputs[k]) for k in ("nav_text", "interact_text") if inputs.get(k))
    house = _report_path(inputs, folder, "front", "house")
    future = _report_path(inputs, folder, "future")
    surroundings = None
    if house is not None and future is not None and inputs.get("room"):
        for path, key in ((house, "front"), (future, "future")):
            if not path.exists():
                raise ViewerInputError(f"{report_file}: inputs.{key} {path} is not there")
        room, _ = find_room(house, future, str(inputs["room"]))
        # `chairs`: the seats of a plan; `chair` the seat generate chose (also for --target auto).
        target = inputs.get("chairs") or inputs.get("chair") or (
            inputs.get("target") if inputs.get("target") != "auto" else None)
        surroundings = room_surroundings(room, highlight=target)
    return Panel(folder.name, text, joints.astype(np.float32), float(report.get("fps", 20.0)), surroundings)
