"""Tiny procedural datasets in the Loco-3D-FRONT and SAMP augmentation contracts, for tests,
benchmarks and smoke runs without the real builds.

Rooms are rectangles with one box obstacle; motions are constant-speed arcs from the canonical
origin facing +Z, placed in a room by a random rigid transform. Features are zeros and joints are
the target skeleton carried along the root: the model does not read them. The files are written
by the contract's writer, so they are what a build writes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy.ndimage import distance_transform_edt

from contract.jsonable import config_hash
from loco3dfront.meshes import RAW_MODEL_NAME
from contract.manifest import Manifest, NormStats, ShardFile, shard_relpath, write_manifest
from contract.parquet import write_table_file
from contract.schema import SCHEMA_VERSION, TableSchema
from contract.tables import (CHAIR_REJECTS, CHAIRS, DATASETS, INTERACTIONS, LOCO3DFRONT, PAIRS, REJECTS, ROOMS, SAMPAUG,
                             SAMPAUG_REJECTS)
from motion.features import FEATURE_DIM, features_to_joints, joints_to_features
from motion.geometry import rigid_transform, transform_points
from motion.root import features_to_root, interaction_vector
from motion.seeding import item_rng
from motion.skeleton import JOINT_NAMES, target_skeleton_positions
from motion.synth.locomotion import synthesize_locomotion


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
    floor = np.ones((cells, cells), dtype=np.uint8)
    floor[:4], floor[-4:], floor[:, :4], floor[:, -4:] = 0, 0, 0, 0
    walkable = floor.copy()
    box = rng.integers(cells // 4, cells // 2, size=2)
    corner = rng.integers(cells // 8, cells - box - cells // 8)
    walkable[corner[0]: corner[0] + box[0], corner[1]: corner[1] + box[1]] = 0
    sdf = (distance_transform_edt(walkable) - distance_transform_edt(1 - walkable)) * cfg.resolution
    blocked = floor.astype(bool) & ~walkable.astype(bool)
    height_min = np.where(blocked, 0.0, np.inf).astype(np.float32)
    height_max = np.where(blocked, 0.8, -np.inf).astype(np.float32)
    return {
        "room_id": f"house{index}_room", "mirrored": False, "split": "train", "room_type": "LivingRoom",
        "house_path": f"house{index}.json", "instance_id": "room", "floor_height": 0.0,
        "area_m2": float(floor.sum()) * cfg.resolution ** 2, "num_furniture": 1, "resolution": cfg.resolution,
        "origin_x": -0.5 * cfg.room_size, "origin_z": -0.5 * cfg.room_size, "center_x": 0.0, "center_z": 0.0,
        "height": cells, "width": cells, "floor": floor, "walkable": walkable,
        "signed_distance": sdf.astype(np.float32), "height_min": height_min, "height_max": height_max,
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


def _pair_row(split: str, index: int, cfg: SyntheticConfig) -> dict:
    sample_id = f"{split}{index:04d}"
    rng = item_rng(cfg.seed, sample_id)
    frames = int(rng.integers(cfg.min_frames, cfg.max_frames + 1))
    root, turn = _arc_root(rng, frames)
    yaw = rng.uniform(-np.pi, np.pi)
    x, z = rng.uniform(-1.5, 1.5, size=2)
    c2w = rigid_transform(yaw, (x, 0.0, z))
    pelvis_world = transform_points(c2w, root[:, :3].astype(np.float64))
    skeleton = target_skeleton_positions() - target_skeleton_positions()[0]
    motion_id = f"m{index:04d}"
    return {
        "sample_id": sample_id, "motion_id": motion_id, "source_motion_id": motion_id,
        "room_id": f"house{int(rng.integers(cfg.num_rooms))}_room", "mirrored": False,
        "split": split, "texts": _caption(turn), "fps": 20.0, "num_frames": frames,
        "joints_world": (pelvis_world[:, None] + skeleton[None]).astype(np.float32), "root": root,
        "features": np.zeros((frames, FEATURE_DIM), np.float32), "canonical_to_world": c2w,
        "start_root": root[0], "goal_root": root[-1],
    }


def _write(root: Path, table: TableSchema, split: str, index: int, count: int, rows: list[dict]) -> ShardFile:
    relpath = shard_relpath(table.name, split, index, count)
    num_rows, digest = write_table_file(root / relpath, rows, table)
    return ShardFile(relpath, split, index, count, num_rows, digest)


def _write_manifest(root: Path, dataset: str, tables: dict[str, list[ShardFile]], stats: dict[str, NormStats],
                    cfg: object, extra: dict) -> None:
    contract = DATASETS[dataset]
    write_manifest(root, Manifest(
        dataset=dataset, schema_version=SCHEMA_VERSION, fps=20.0, joint_names=JOINT_NAMES, tables=tables,
        field_docs={t.name: t.docs for t in contract.tables}, stats=stats, rejects={}, counts={}, config=cfg,
        config_hash=config_hash(cfg), plan_hash=config_hash([dataset, "synthetic", cfg]), extra={"synthetic": True, **extra},
    ))


def _norm_stats(frames: list[np.ndarray]) -> NormStats:
    stacked = np.concatenate(frames).astype(np.float64)
    return NormStats(len(stacked), stacked.mean(0), stacked.std(0) + 1e-3)


def write_synthetic_dataset(root: Path, cfg: SyntheticConfig = SyntheticConfig()) -> Path:
    """Write `pairs`, `rooms`, `rejects` shards and `manifest.json` under `root`; returns root."""
    root = Path(root)
    tables: dict[str, list[ShardFile]] = {"pairs": [], "rooms": [], "rejects": []}
    train_roots = []
    for split, count in zip(("train", "val", "test"), cfg.pairs_per_split):
        rows = [_pair_row(split, i, cfg) for i in range(count)]
        if split == "train":
            train_roots = [row["root"] for row in rows]
        chunks = np.array_split(np.arange(count), cfg.shards_per_split)
        for k, chunk in enumerate(chunks):
            tables["pairs"].append(_write(root, PAIRS, split, k, len(chunks), [rows[i] for i in chunk]))
            tables["rejects"].append(_write(root, REJECTS, split, k, len(chunks), []))
    tables["rooms"].append(_write(root, ROOMS, "train", 0, 1, [_room_row(i, cfg) for i in range(cfg.num_rooms)]))
    root_stats = _norm_stats(train_roots)
    stats = {"root": root_stats,
             "features": NormStats(root_stats.count, np.zeros(FEATURE_DIM), np.ones(FEATURE_DIM))}
    _write_manifest(root, LOCO3DFRONT, tables, stats, cfg, {})
    return root


def _interaction_row(split: str, index: int, cfg: SyntheticConfig, basis_size: int) -> dict:
    """A walking segment (synthesized, so its features are real) standing in for a sitting one,
    with a box chair ahead of its last frame."""
    sample_id = f"{split}-seg{index:04d}"
    rng = item_rng(cfg.seed, sample_id)
    joints = synthesize_locomotion(f"{index:06d}", cfg.seed + {"train": 0, "val": 1, "test": 2}[split]).joints
    features = joints_to_features(joints)[: cfg.max_frames]
    interaction = interaction_vector(features)
    root = features_to_root(features)
    frames = len(features)
    c2w = rigid_transform(rng.uniform(-np.pi, np.pi), (0.0, 0.0, 0.0))
    chair = rigid_transform(0.0, (float(root[-1, 0]), 0.0, float(root[-1, 2]) + 0.4))
    return {
        "sample_id": sample_id, "segment_id": sample_id, "take_id": f"take{index % 3}", "segment_type": "walk_then_sit",
        "mirrored": False, "split": split, "texts": ["a person walks to the chair and sits down"], "fps": 20.0,
        "num_frames": frames, "take_start_frame": 0, "take_end_frame": frames + 1,
        "seated_frames": np.arange(frames - 5, frames, dtype=np.int32),
        "joints_world": transform_points(c2w, features_to_joints(features).astype(np.float64)).astype(np.float32),
        "features": features, "root": root, "interaction": interaction, "canonical_to_world": c2w,
        "model_id": f"chair{index % CHAIRS_PER_SPLIT}", "object_category": "Dining Chair", "object_to_world": c2w @ chair,
        "bps_object": rng.uniform(0.0, 1.0, basis_size).astype(np.float32), "bps_center": chair[:3, 3],
        "start_interaction": interaction[0], "start_root": root[0], "goal_root": root[-1],
        "fit_yaw": 0.0, "fit_scale": 1.0, "fit_height_scale": 1.0, "fit_losses": "{}",
        "verify_contact_distance": 0.0, "verify_penetrating_fraction": 0.0, "verify_max_depth": 0.0,
        "verify_seat_hit_fraction": 1.0, "recovery_residual": 0.0,
    }


CHAIRS_PER_SPLIT = 4


def _write_box_chairs(future: Path) -> None:
    """`chair<k>/raw_model.obj`: a 0.45 m seat box, model space (floor y = 0, front +z)."""
    for index in range(CHAIRS_PER_SPLIT):
        box = trimesh.creation.box((0.45, 0.45, 0.45))
        box.apply_translation((0.0, 0.225, 0.0))
        (future / f"chair{index}").mkdir(parents=True, exist_ok=True)
        box.export(future / f"chair{index}" / RAW_MODEL_NAME, file_type="obj")


def write_synthetic_interactions(root: Path, cfg: SyntheticConfig = SyntheticConfig(), basis_size: int = 256) -> Path:
    """Write a toy SAMP augmentation (`interactions`, `chairs` and both rejects tables, and
    `manifest.json` with its BPS basis) under `root`, `cfg.pairs_per_split` segments per split,
    with box chairs in `root/3D-FUTURE-model` (the manifest's `extra.future`); returns root."""
    root = Path(root)
    future = root / "3D-FUTURE-model"
    _write_box_chairs(future)
    tables: dict[str, list[ShardFile]] = {"interactions": [], "rejects": [], "chairs": [], "chair_rejects": []}
    train_rows = []
    for split, count in zip(("train", "val", "test"), cfg.pairs_per_split):
        rows = [_interaction_row(split, i, cfg, basis_size) for i in range(count)]
        train_rows += rows if split == "train" else []
        tables["interactions"].append(_write(root, INTERACTIONS, split, 0, 1, rows))
        tables["rejects"].append(_write(root, SAMPAUG_REJECTS, split, 0, 1, []))
        chairs = [{"model_id": f"chair{k}", "split": split, "category": "Dining Chair", "super_category": "Chair",
                   "repair": "none", "num_faces": 12, "volume_m3": 0.1, "bounds": np.array([[-0.2, 0, -0.2], [0.2, 0.9, 0.2]])}
                  for k in range(CHAIRS_PER_SPLIT)]
        tables["chairs"].append(_write(root, CHAIRS, split, 0, 1, chairs))
        tables["chair_rejects"].append(_write(root, CHAIR_REJECTS, split, 0, 1, []))
    stats = {name: _norm_stats([row[name] for row in train_rows]) for name in ("features", "interaction")}
    basis = item_rng(cfg.seed, "basis").uniform(-1.0, 1.0, (basis_size, 3))
    _write_manifest(root, SAMPAUG, tables, stats, cfg, {"bps": {"basis": basis.round(7).tolist(), "radius": 1.0},
                                                        "future": str(future)})
    return root
