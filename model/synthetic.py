"""A tiny procedural dataset in the Loco-3D-FRONT shard contract, for tests, benchmarks and
smoke runs without the real build.

Rooms are rectangles with one box obstacle; motions are constant-speed arcs from the canonical
origin facing +Z, placed in a room by a random rigid transform. Features are zeros and joints are
the target skeleton carried along the root: the model does not read them.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from scipy.ndimage import distance_transform_edt

from motion.seeding import item_rng
from motion.skeleton import NUM_JOINTS, target_skeleton_positions

SCHEMA_VERSION = "1.0"
FEATURE_DIM = 263


@dataclass
class SyntheticConfig:
    """Sizes of the toy dataset.

    Args:
        pairs_per_split: rows per split ("train", "val", "test").
        num_rooms: rooms shared by all splits.
        min_frames, max_frames: clip length range (frames at 20 fps).
        shards_per_split: pairs shards per split.
        room_size: room side in metres; resolution: metres per map cell.
        seed: global seed.
    """

    pairs_per_split: tuple[int, int, int] = (24, 6, 6)
    num_rooms: int = 3
    min_frames: int = 30
    max_frames: int = 80
    shards_per_split: int = 2
    room_size: float = 8.0
    resolution: float = 0.05
    seed: int = 0


def _room_row(index: int, cfg: SyntheticConfig) -> dict:
    rng = item_rng(cfg.seed, f"room{index}")
    cells = int(round(cfg.room_size / cfg.resolution))
    walkable = np.ones((cells, cells), dtype=np.uint8)
    walkable[:4], walkable[-4:], walkable[:, :4], walkable[:, -4:] = 0, 0, 0, 0
    box = rng.integers(cells // 4, cells // 2, size=2)
    corner = rng.integers(cells // 8, cells - box - cells // 8)
    walkable[corner[0]: corner[0] + box[0], corner[1]: corner[1] + box[1]] = 0
    sdf = (distance_transform_edt(walkable) - distance_transform_edt(1 - walkable)) * cfg.resolution
    return {
        "room_id": f"house{index}_room", "mirrored": False, "resolution": cfg.resolution,
        "origin_x": -0.5 * cfg.room_size, "origin_z": -0.5 * cfg.room_size,
        "height": cells, "width": cells, "walkable": walkable.ravel().tolist(),
        "signed_distance": sdf.astype(np.float32).ravel().tolist(),
        "height_min": 0.0, "height_max": 2.8, "house_path": f"house{index}.json", "instance_id": "room",
    }


def _arc_root(rng: np.random.Generator, frames: int) -> tuple[np.ndarray, float]:
    speed = rng.uniform(0.8, 1.5) / 20.0
    turn = rng.uniform(-0.04, 0.04)
    theta = np.arange(frames) * turn
    steps = np.stack([np.sin(theta), np.cos(theta)], -1) * speed
    xz = np.concatenate([[[0.0, 0.0]], np.cumsum(steps[:-1], axis=0)])
    y = 0.92 + 0.02 * np.sin(np.arange(frames) * 0.6)
    root = np.stack([xz[:, 0], y, xz[:, 1], np.cos(theta), np.sin(theta)], -1)
    return root.astype(np.float32), turn


def _caption(turn: float) -> list[str]:
    if turn > 0.015:
        return ["a person walks and turns left", "someone walks in a curve to the left"]
    if turn < -0.015:
        return ["a person walks and turns right", "someone walks in a curve to the right"]
    return ["a person walks forward", "someone walks straight ahead"]


def _rigid(yaw: float, x: float, z: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, 0, s, x], [0, 1, 0, 0], [-s, 0, c, z], [0, 0, 0, 1]], dtype=np.float64)


def _pair_row(split: str, index: int, cfg: SyntheticConfig) -> dict:
    sample_id = f"{split}{index:04d}"
    rng = item_rng(cfg.seed, sample_id)
    frames = int(rng.integers(cfg.min_frames, cfg.max_frames + 1))
    root, turn = _arc_root(rng, frames)
    c2w = _rigid(rng.uniform(-np.pi, np.pi), *rng.uniform(-1.5, 1.5, size=2))
    pelvis_world = root[:, :3] @ c2w[:3, :3].T + c2w[:3, 3]
    skeleton = target_skeleton_positions() - target_skeleton_positions()[0]
    joints = pelvis_world[:, None] + skeleton[None]
    return {
        "sample_id": sample_id, "motion_id": f"m{index:04d}",
        "room_id": f"house{int(rng.integers(cfg.num_rooms))}_room", "mirrored": False,
        "split": split, "texts": _caption(turn), "fps": 20.0, "num_frames": frames,
        "joints_world": joints.astype(np.float32).ravel().tolist(), "root": root.ravel().tolist(),
        "features": np.zeros((frames - 1) * FEATURE_DIM, np.float32).tolist(),
        "canonical_to_world": c2w.ravel().tolist(),
        "start_pose": root[0].tolist(), "goal_pose": root[-1].tolist(),
    }


PAIRS_SCHEMA = pa.schema([
    ("sample_id", pa.string()), ("motion_id", pa.string()), ("room_id", pa.string()),
    ("mirrored", pa.bool_()), ("split", pa.string()), ("texts", pa.list_(pa.string())),
    ("fps", pa.float32()), ("num_frames", pa.int32()), ("joints_world", pa.list_(pa.float32())),
    ("root", pa.list_(pa.float32())), ("features", pa.list_(pa.float32())),
    ("canonical_to_world", pa.list_(pa.float64())), ("start_pose", pa.list_(pa.float32())),
    ("goal_pose", pa.list_(pa.float32())),
])
ROOMS_SCHEMA = pa.schema([
    ("room_id", pa.string()), ("mirrored", pa.bool_()), ("resolution", pa.float32()),
    ("origin_x", pa.float32()), ("origin_z", pa.float32()), ("height", pa.int32()),
    ("width", pa.int32()), ("walkable", pa.list_(pa.uint8())), ("signed_distance", pa.list_(pa.float32())),
    ("height_min", pa.float32()), ("height_max", pa.float32()), ("house_path", pa.string()),
    ("instance_id", pa.string()),
])


def _write(root: Path, relative: str, rows: list[dict], schema: pa.Schema, split: str) -> dict:
    path = root / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(rows, schema=schema), path, row_group_size=64)
    return {"path": relative, "split": split, "rows": len(rows),
            "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}


def write_synthetic_dataset(root: Path, cfg: SyntheticConfig = SyntheticConfig()) -> Path:
    """Write `pairs`, `rooms`, `rejects` shards and `manifest.json` under `root`; returns root."""
    root = Path(root)
    tables: dict[str, list[dict]] = {"pairs": [], "rooms": [], "rejects": []}
    train_roots = []
    for split, count in zip(("train", "val", "test"), cfg.pairs_per_split):
        rows = [_pair_row(split, i, cfg) for i in range(count)]
        if split == "train":
            train_roots = [np.asarray(r["root"]).reshape(-1, 5) for r in rows]
        chunks = np.array_split(np.arange(count), cfg.shards_per_split)
        for k, chunk in enumerate(chunks):
            name = f"pairs/{split}-{k:05d}-of-{len(chunks):05d}.parquet"
            tables["pairs"].append(_write(root, name, [rows[i] for i in chunk], PAIRS_SCHEMA, split))
    rooms = [_room_row(i, cfg) for i in range(cfg.num_rooms)]
    tables["rooms"].append(_write(root, "rooms/all-00000-of-00001.parquet", rooms, ROOMS_SCHEMA, "all"))
    stacked = np.concatenate(train_roots)
    manifest = {
        "schema_version": SCHEMA_VERSION, "fps": 20.0,
        "joint_names": [f"j{i}" for i in range(NUM_JOINTS)],
        "stats": {
            "root": {"mean": stacked.mean(0).tolist(), "std": (stacked.std(0) + 1e-3).tolist()},
            "features": {"mean": [0.0] * FEATURE_DIM, "std": [1.0] * FEATURE_DIM},
        },
        "tables": tables, "rejects": {},
    }
    (root / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return root
