"""Shard completion markers: `_complete/[<stage>/]<split>-<i:05d>-of-<n:05d>.json`, written last,
with the row count and sha256 of each of the shard's table files (the files themselves are
written by `contract.parquet`, atomically). A rerun keeps a shard whose marker belongs to the
same plan and whose files still hash the same.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from contract.atomic import atomic_write_json, sha256_file
from contract.manifest import shard_stem
from pipelines.build.stats import RunningStats

COMPLETE_DIR = "_complete"


def marker_dir(dataset_dir: Path, stage: str = "") -> Path:
    """Where a build (or one stage of a multi-stage build) keeps its completion markers."""
    return Path(dataset_dir) / COMPLETE_DIR / stage if stage else Path(dataset_dir) / COMPLETE_DIR


def marker_path(dataset_dir: Path, split: str, index: int, count: int, stage: str = "") -> Path:
    return marker_dir(dataset_dir, stage) / f"{shard_stem(split, index, count)}.json"


@dataclass(frozen=True)
class TableFile:
    """One written table file of a shard."""

    path: str  # relative to the dataset directory
    rows: int
    sha256: str


@dataclass(frozen=True)
class ShardMarker:
    """Completion record of one shard: what it wrote and what it counted.

    `rejects` are reason counts read from the shard's rejects table; `counts` are the shard
    function's own counters; `stats` are partial normalisation statistics (stats split only).
    `built_on` says where the shard was built (`host`; on a Ray node other than the build's own,
    also `ray_node_id` and `node_ip`): provenance only, never part of the plan or the manifest.
    `process` (`pid`, `peak_rss_bytes`: the process's peak RSS at the end of the shard,
    `seconds`: the shard's) travels back to the build with a freshly built marker and is never
    written, so that markers stay the same bytes whichever process builds them.
    """

    plan_hash: str
    split: str
    index: int
    count: int
    num_items: int
    tables: dict[str, TableFile]
    counts: dict[str, int] = field(default_factory=dict)
    rejects: dict[str, int] = field(default_factory=dict)
    stats: dict[str, RunningStats] = field(default_factory=dict)
    built_on: dict[str, str] = field(default_factory=dict, compare=False)
    process: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def name(self) -> str:
        return shard_stem(self.split, self.index, self.count)

    def to_json(self) -> dict[str, Any]:
        return {
            "plan_hash": self.plan_hash,
            "split": self.split,
            "index": self.index,
            "count": self.count,
            "num_items": self.num_items,
            "tables": {k: vars(v) for k, v in sorted(self.tables.items())},
            "counts": dict(sorted(self.counts.items())),
            "rejects": dict(sorted(self.rejects.items())),
            "stats": {k: v.to_json() for k, v in sorted(self.stats.items())},
            "built_on": dict(sorted(self.built_on.items())),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> ShardMarker:
        return cls(
            plan_hash=data["plan_hash"],
            split=data["split"],
            index=int(data["index"]),
            count=int(data["count"]),
            num_items=int(data["num_items"]),
            tables={k: TableFile(**v) for k, v in data["tables"].items()},
            counts={k: int(v) for k, v in data["counts"].items()},
            rejects={k: int(v) for k, v in data["rejects"].items()},
            stats={k: RunningStats.from_json(v) for k, v in data["stats"].items()},
            built_on={str(k): str(v) for k, v in data.get("built_on", {}).items()},  # older markers: none
        )


def write_marker(dataset_dir: Path, marker: ShardMarker, stage: str = "") -> None:
    atomic_write_json(marker_path(dataset_dir, marker.split, marker.index, marker.count, stage), marker.to_json())


def read_valid_marker(
    dataset_dir: Path, split: str, index: int, count: int, plan_hash: str, stage: str = ""
) -> ShardMarker | None:
    """The shard's marker if it belongs to `plan_hash` and every listed file still hashes the same.

    Anything else (no marker, unreadable marker, other plan, missing or changed file) is None:
    the shard must be (re)built.
    """
    path = marker_path(dataset_dir, split, index, count, stage)
    try:
        marker = ShardMarker.from_json(json.loads(path.read_text()))
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if marker.plan_hash != plan_hash:
        return None
    for table_file in marker.tables.values():
        file_path = Path(dataset_dir) / table_file.path
        if not file_path.is_file() or sha256_file(file_path) != table_file.sha256:
            return None
    return marker
