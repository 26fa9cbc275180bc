"""A tiny procedural dataset for the executor tests, with file-controlled fault injection.

Faults are switched by files in `config.control_dir` (so a rerun keeps the same config):
`raise-<shard>` makes that shard raise, `exit-<shard>` kills the process once (the file is
consumed); every call appends a line to `calls-<shard>`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from contract.schema import Column, TableSchema
from contract.tables import DatasetContract, StatsColumn
from motion.seeding import item_rng
from pipelines.build.executor import DatasetSpec, plan_shards

DIM = 3
PAIRS = TableSchema("fake", "pairs", "items with features", (
    Column("item_id", pa.string(), "item id"),
    Column("num_frames", pa.int32(), "frames T"),
    Column("features", pa.float32(), "features", ("num_frames", DIM)),
))
REJECTS = TableSchema("fake", "rejects", "rejected items", (
    Column("item_id", pa.string(), "item id"),
    Column("reason", pa.string(), "why the item was rejected"),
))
CONTRACT = DatasetContract("fake", "the executor tests' dataset", (PAIRS, REJECTS),
                           (("features", StatsColumn("pairs", "features", DIM)),))


@dataclass(frozen=True)
class FakeConfig:
    control_dir: str
    seed: int = 7


def build_shard(task) -> dict:
    """Items with an even draw become rows; the others are rejected as `too_small`."""
    control = Path(task.config.control_dir)
    with open(control / f"calls-{task.name}", "a") as handle:
        handle.write("call\n")
    if (control / f"raise-{task.name}").exists():
        raise RuntimeError(f"injected failure in {task.name}")
    exit_flag = control / f"exit-{task.name}"
    if exit_flag.exists():
        exit_flag.unlink()
        os._exit(3)
    pairs = {"item_id": [], "num_frames": [], "features": []}
    rejects = {"item_id": [], "reason": []}
    for item in task.item_ids:
        rng = item_rng(task.config.seed, item)
        if rng.integers(4) == 0:
            rejects["item_id"].append(item)
            rejects["reason"].append("too_small")
            continue
        frames = int(rng.integers(1, 6))
        pairs["item_id"].append(item)
        pairs["num_frames"].append(frames)
        pairs["features"].append((rng.normal(size=(frames, DIM)) * 3 + 1).astype(np.float32).ravel())
    return {"tables": {"pairs": pairs, "rejects": rejects}, "counts": {"kept": len(pairs["item_id"])}}


def spec(**changes) -> DatasetSpec:
    return DatasetSpec(name="fake", tables={"pairs": PAIRS, "rejects": REJECTS},
                       stats_columns=dict(CONTRACT.stats), **changes)


def tasks(control_dir: Path, num_train: int = 10, num_test: int = 3, items_per_shard: int = 3):
    items = {
        "train": [f"m{i:03d}" for i in range(num_train)],
        "test": [f"t{i:03d}" for i in range(num_test)],
    }
    return plan_shards(items, items_per_shard, "fake", FakeConfig(str(control_dir)))
