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

from motion.seeding import item_rng
from pipelines.executor import DatasetSpec, StatsColumn, plan_shards

DIM = 3
SCHEMAS = {
    "pairs": pa.schema(
        [("item_id", pa.string()), ("num_frames", pa.int32()), ("features", pa.list_(pa.float32()))]
    ),
    "rejects": pa.schema([("item_id", pa.string()), ("reason", pa.string())]),
}
DOCS = {
    "pairs": {"item_id": "item id", "num_frames": "frames T", "features": f"flat T x {DIM} float32"},
    "rejects": {"item_id": "item id", "reason": "why the item was rejected"},
}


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


def spec(schema_version: str = "1.0") -> DatasetSpec:
    return DatasetSpec(
        name="fake",
        schema_version=schema_version,
        tables=SCHEMAS,
        field_docs=DOCS,
        stats_columns={"features": StatsColumn("pairs", "features", DIM)},
    )


def tasks(control_dir: Path, num_train: int = 10, num_test: int = 3, items_per_shard: int = 3):
    items = {
        "train": [f"m{i:03d}" for i in range(num_train)],
        "test": [f"t{i:03d}" for i in range(num_test)],
    }
    return plan_shards(items, items_per_shard, "fake", FakeConfig(str(control_dir)))
