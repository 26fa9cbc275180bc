"""The Loco-3D-FRONT build: rooms -> floor maps (stage `rooms`), clips -> placed pairs (`pairs`).

Both stages are plain per-shard functions (`build_rooms_shard`, `build_pairs_shard`) that the
executor in `pipelines` runs locally or on Ray; this module only plans items and splits and turns
items into rows. Splits are disjoint by motion (a clip and its mirror together, sub-clips with
their source motion) and by house (so by room): a clip is only placed into rooms of its split.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pyarrow as pa

from contract.dataset import open_dataset
from contract.parquet import read_table_file
from contract.tables import LOCO3DFRONT
from loco3dfront.floormap import FloorMap, RoomRasterConfig, rasterize_room
from loco3dfront.front import HouseFormatError, ReadConfig, read_house, room_filter_reason
from loco3dfront.grid import Grid
from loco3dfront.meshes import MeshLibrary, MeshLoadError
from loco3dfront.model_info import ModelInfo, ModelInfoError
from loco3dfront.motion_splits import MotionSplits, Unlisted, motion_splits
from loco3dfront.pairs import PairConfig, place_clip
from loco3dfront.room_types import DEFAULT_ROOM_GROUPS
from loco3dfront.selection import SelectionConfig, locomotion_reason
from motion.features import joints_to_features
from motion.formats.humanml3d import SkipLog, iter_humanml3d
from motion.seeding import SplitConfig, ranked_split


@dataclass(frozen=True)
class LocoBuildConfig:
    """Everything that determines a Loco-3D-FRONT build's bytes.

    Args:
        humanml3d: the HumanML3D folder (`new_joints/`, `new_joint_vecs/`, `texts/`, split
            files), real or procedural.
        front: the folder of 3D-FRONT house JSON files, real or procedural.
        future: the 3D-FUTURE-model folder (`model_info.json`, one folder of `raw_model.obj`
            per model) the houses' furniture refers to.
        out: the dataset directory (the pairs stage reads the rooms stage's table from it).
        seed: global seed; every item's generator derives from it and the item id.
        fps: frame rate of the motions (HumanML3D's 20 fps; clips are resampled to it).
        max_motions: keep only the first N motion files (sorted ids) when set (debug runs).
        unlisted_motions: a motion in none of the HumanML3D folder's split files (train.txt,
            val.txt, test.txt) is left out and counted ("leave_out") or put in train ("train").
        motions_per_shard: motion files per pairs shard (one task of the executor).
        houses_per_shard: house JSON files per rooms shard.
        room_groups: the room types that get locomotion (3D-FRONT types grouped, e.g. living
            covers LivingRoom and LivingDiningRoom).
        min_room_area: rooms with less floor (m^2) are left out and counted.
        max_room_area: rooms with more floor (m^2) are left out and counted.
    """

    humanml3d: str
    front: str
    future: str
    out: str
    seed: int = 0
    fps: float = 20.0
    max_motions: int | None = None
    unlisted_motions: Unlisted = "leave_out"
    motions_per_shard: int = 24
    houses_per_shard: int = 8
    room_groups: tuple[str, ...] = tuple(DEFAULT_ROOM_GROUPS)
    min_room_area: float = 6.0
    max_room_area: float = 200.0
    splits: SplitConfig = SplitConfig()
    selection: SelectionConfig = SelectionConfig()
    pairs: PairConfig = PairConfig()
    raster: RoomRasterConfig = RoomRasterConfig()
    reader: ReadConfig = ReadConfig()


# --- stage 1: rooms ---------------------------------------------------------------------------

def house_items(config: LocoBuildConfig) -> dict[str, list[str]]:
    """House JSON stems by split: ranked by a seeded draw, so that with a few houses every split
    that should have rooms gets at least one (a clip only goes into rooms of its split)."""
    stems = sorted(p.stem for p in Path(config.front).glob("*.json"))
    return ranked_split(stems, config.seed, "house", config.splits.val, config.splits.test)


@lru_cache(maxsize=4)
def _future(future_dir: str) -> tuple[ModelInfo, MeshLibrary]:
    return ModelInfo.for_future_dir(Path(future_dir)), MeshLibrary(Path(future_dir))


def _room_row(room, floor_map: FloorMap, split: str, front: Path) -> dict:
    grid = floor_map.grid
    return {
        "room_id": room.room_id, "mirrored": floor_map.mirrored, "split": split,
        "room_type": room.room_type, "house_path": str(Path(room.house_path).relative_to(front)),
        "instance_id": room.instance_id, "floor_height": float(room.floor_height),
        "area_m2": float(room.area), "num_furniture": len(room.furniture),
        "resolution": grid.resolution, "origin_x": grid.origin[0], "origin_z": grid.origin[1],
        "center_x": grid.center[0], "center_z": grid.center[1],
        "height": grid.shape[0], "width": grid.shape[1],
        "floor": floor_map.floor.astype(np.uint8), "walkable": floor_map.walkable.astype(np.uint8),
        "signed_distance": floor_map.signed_distance, "height_min": floor_map.height_min,
        "height_max": floor_map.height_max,
    }


def build_rooms_shard(task) -> dict:
    """Read and rasterise the houses of one shard: room rows (and mirrored), skips as rejects."""
    config: LocoBuildConfig = task.config
    front = Path(config.front)
    rows, rejects = [], []
    counts: Counter[str] = Counter()
    try:
        model_info, meshes = _future(config.future)
    except ModelInfoError as error:
        raise RuntimeError(f"{config.future}: {error}") from error
    groups = frozenset(config.room_groups)
    for stem in task.item_ids:
        path = front / f"{stem}.json"
        try:
            house = read_house(path, Path(config.future), model_info, meshes, config.reader)
        except HouseFormatError as error:
            rejects.append({"item": path.name, "reason": "bad_house_json", "details": str(error)})
            continue
        counts.update({f"skipped:{reason}": n for reason, n in house.skips.items()})
        for room in house.rooms:
            reason = room_filter_reason(room, groups, config.min_room_area, config.max_room_area)
            if reason:
                counts[f"filtered:{reason}"] += 1
                continue
            try:
                floor_map = rasterize_room(room, config.raster)
            except MeshLoadError as error:
                rejects.append({"item": room.room_id, "reason": "bad_model_mesh", "details": str(error)})
                continue
            rows.append(_room_row(room, floor_map, task.split, front))
            rows.append(_room_row(room, floor_map.mirrored_map(), task.split, front))
            counts["rooms"] += 1
    return {"tables": {"rooms": rows, "room_rejects": rejects},
            "counts": dict(counts)}


def floor_map_from_row(row: dict) -> FloorMap:
    """A FloorMap rebuilt from a `rooms` table row."""
    shape = (int(row["height"]), int(row["width"]))
    grid = Grid((row["center_x"], row["center_z"]), shape, float(row["resolution"]))
    arr = lambda name, dtype: np.asarray(row[name], dtype=dtype).reshape(shape)  # noqa: E731
    return FloorMap(
        room_id=row["room_id"], grid=grid, floor=arr("floor", bool), walkable=arr("walkable", bool),
        signed_distance=arr("signed_distance", np.float32), height_min=arr("height_min", np.float32),
        height_max=arr("height_max", np.float32), mirrored=bool(row["mirrored"]),
    )


# --- stage 2: pairs ---------------------------------------------------------------------------

def motion_items(config: LocoBuildConfig) -> MotionSplits:
    """Motion file ids by split (`loco3dfront.motion_splits`: the HumanML3D folder's split
    files, else a seeded draw)."""
    return motion_splits(Path(config.humanml3d), config.seed, config.splits, config.max_motions,
                         config.unlisted_motions)


_RASTERS = {"floor": bool, "walkable": bool, "signed_distance": np.float32, "height_min": np.float32,
            "height_max": np.float32}


def floor_maps_from_table(rooms: pa.Table) -> Iterator[tuple[dict, FloorMap]]:
    """Each row of a `rooms` table as (its scalar columns, its FloorMap): the same maps as
    `floor_map_from_row`, with the rasters taken from the columns' buffers instead of Python
    lists (a list of floats per cell is most of a split's memory otherwise)."""
    scalars = rooms.drop_columns(list(_RASTERS)).to_pylist()
    rasters = {}
    for name in _RASTERS:
        column = rooms.column(name).combine_chunks()
        rasters[name] = (column.offsets.to_numpy(), column.values.to_numpy(zero_copy_only=False))
    for i, row in enumerate(scalars):
        shape = (int(row["height"]), int(row["width"]))
        grid = Grid((row["center_x"], row["center_z"]), shape, float(row["resolution"]))
        arrays = {name: np.array(values[offsets[i]:offsets[i + 1]], dtype=dtype).reshape(shape)
                  for name, dtype in _RASTERS.items() for offsets, values in [rasters[name]]}
        yield row, FloorMap(room_id=row["room_id"], grid=grid, mirrored=bool(row["mirrored"]), **arrays)


@lru_cache(maxsize=1)
def _split_rooms(out: str, split: str) -> tuple[tuple[str, ...], dict[str, FloorMap], dict[str, float]]:
    """The split's non-mirrored floor maps, read back from the rooms stage's shards one file at
    a time (a worker holds one split's: shards come split by split)."""
    maps: dict[str, FloorMap] = {}
    heights: dict[str, float] = {}
    rooms = open_dataset(Path(out), LOCO3DFRONT, stage="rooms")
    schema = rooms.schema("rooms")
    for path in rooms.paths("rooms", split):
        table = read_table_file(path, schema, filters=[("mirrored", "=", False)])
        for row, floor_map in floor_maps_from_table(table):
            maps[row["room_id"]] = floor_map
            heights[row["room_id"]] = float(row["floor_height"])
    return tuple(sorted(maps)), maps, heights


def _clip_features(clip) -> np.ndarray:
    if clip.features is not None:
        return np.asarray(clip.features, dtype=np.float32)
    return joints_to_features(clip.joints)


def build_pairs_shard(task) -> dict:
    """Read, select, place and mirror the clips of one shard's motion files: the pairs come as a
    generator (written a row group at a time); rejects and counts fill as it runs."""
    rejects: list[dict] = []
    counts: Counter[str] = Counter(pairs=0)
    return {"tables": {"pairs": _pair_rows(task, rejects, counts), "rejects": rejects}, "counts": counts}


def _pair_rows(task, rejects: list[dict], counts: Counter[str]) -> Iterator[dict]:
    """The shard's pair rows in motion order; fills `rejects` and `counts` on the way."""
    config: LocoBuildConfig = task.config
    room_ids, maps, heights = _split_rooms(config.out, task.split)
    for motion_id in task.item_ids:
        skips = SkipLog()
        clips = list(iter_humanml3d(
            Path(config.humanml3d), ids=[motion_id], min_frames=config.selection.min_frames,
            max_frames=config.selection.max_frames, fps=config.fps, seed=config.seed, skips=skips,
        ))
        for item, kind, detail in skips.entries():
            rejects.append({"item": item, "reason": kind, "details": detail})
        for clip in clips:
            texts = [c.text for c in clip.captions]
            reason = locomotion_reason(texts, len(clip.joints), config.selection)
            if reason is not None:
                counts[f"selection_dropped:{reason}"] += 1
                continue
            counts["selection_kept"] += 1
            if not room_ids:
                rejects.append({"item": clip.motion_id, "reason": "no_rooms_in_split", "details": task.split})
                continue
            try:
                features = _clip_features(clip)
            except ValueError as error:
                rejects.append({"item": clip.motion_id, "reason": "bad_motion", "details": str(error)})
                continue
            placed = place_clip(clip.motion_id, texts, features, list(room_ids), maps.__getitem__,
                                heights.__getitem__, config.seed, config.fps, config.pairs)
            counts["candidates_evaluated"] += placed.candidates_evaluated
            counts["body_checks"] += placed.body_checks
            counts.update({f"room_failures:{r}": n for r, n in placed.failures.items()})
            if placed.reject_reason is not None:
                rejects.append({"item": clip.motion_id, "reason": placed.reject_reason,
                                "details": placed.reject_details})
                continue
            counts["clips_placed"] += 1
            counts["pairs"] += len(placed.rows)
            for row in placed.rows:
                yield {**row, "source_motion_id": motion_id, "split": task.split}
