"""The dataset manifest (`<dataset_dir>/manifest.json`).

Keys (stable contract):

- `manifest_format`: version of this file's layout;
- `schema_version`: the contract version of the tables (`contract.schema.SCHEMA_VERSION`);
- `dataset`, `fps`, `joint_names`;
- `tables`: `{table: [{path, split, shard_index, num_shards, rows, sha256}, ...]}` in shard order;
- `field_docs`: `{table: {column: doc}}`;
- `stats`: `{name: {count, mean: [...], std: [...]}}` over the stats split (train);
- `rejects`: `{split: {reason: n}}` from the rejects tables; `counts`: `{split: {key: n}}` from
  the shard function's counters;
- `config`, `config_hash`, `plan_hash`, `extra` (the builds record there, among others, how
  items were split: `extra["splits"]` holds the `rule` and its counts).

A build made in stages (rooms, then pairs) also keeps one manifest per finished stage,
`_manifest.<stage>.json`, which later stages read.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from contract.atomic import atomic_write_json
from contract.errors import DatasetError
from contract.jsonable import to_jsonable

MANIFEST_FORMAT = 1
MANIFEST_NAME = "manifest.json"


def shard_stem(split: str, index: int, count: int) -> str:
    """`<split>-<index:05d>-of-<count:05d>`, the name shared by a shard's files and marker."""
    return f"{split}-{index:05d}-of-{count:05d}"


def shard_relpath(table: str, split: str, index: int, count: int) -> str:
    """Path of one table file of a shard, relative to the dataset directory (POSIX form):
    `<table>/<split>-<index:05d>-of-<count:05d>.parquet`."""
    return f"{table}/{shard_stem(split, index, count)}.parquet"


def manifest_name(stage: str = "") -> str:
    """`manifest.json`, or `_manifest.<stage>.json` for one stage of a staged build."""
    return f"_manifest.{stage}.json" if stage else MANIFEST_NAME


@dataclass(frozen=True)
class ShardFile:
    """One table file of one shard, as listed in the manifest."""

    path: str
    split: str
    shard_index: int
    num_shards: int
    rows: int
    sha256: str


@dataclass(frozen=True)
class NormStats:
    """Per-dimension mean and population std of one quantity over the stats split."""

    count: int
    mean: np.ndarray
    std: np.ndarray


@dataclass(frozen=True)
class Manifest:
    """A complete dataset build (or stage); see the module docstring for the JSON layout."""

    dataset: str
    schema_version: str
    fps: float
    joint_names: tuple[str, ...]
    tables: dict[str, list[ShardFile]]
    field_docs: dict[str, dict[str, str]]
    stats: dict[str, NormStats]
    rejects: dict[str, dict[str, int]]
    counts: dict[str, dict[str, int]]
    config: Any
    config_hash: str
    plan_hash: str
    extra: dict[str, Any] = field(default_factory=dict)
    manifest_format: int = MANIFEST_FORMAT

    def files(self, table: str, split: str | None = None) -> list[ShardFile]:
        """The table's shard files (optionally of one split), in manifest order."""
        if table not in self.tables:
            raise KeyError(f"dataset {self.dataset!r} has no table {table!r} (has {sorted(self.tables)})")
        return [f for f in self.tables[table] if split is None or f.split == split]

    def splits(self) -> list[str]:
        return sorted({f.split for files in self.tables.values() for f in files})

    def num_rows(self, table: str, split: str | None = None) -> int:
        return sum(f.rows for f in self.files(table, split))

    def norm_stats(self, name: str, where: str = MANIFEST_NAME) -> NormStats:
        """Normalisation statistics of one quantity; DatasetError if missing or degenerate.

        Checked here, not on load: constant channels of a quantity a reader does not normalise
        (e.g. some procedural rot6d features) must not block reading the rest.
        """
        if name not in self.stats:
            raise DatasetError(f"{where}: no stats for {name!r} (has {sorted(self.stats)})")
        stats = self.stats[name]
        if np.any(stats.std <= 0):
            raise DatasetError(f"{where}: stats[{name!r}].std has non-positive entries at "
                               f"{np.flatnonzero(stats.std <= 0).tolist()}")
        return stats

    def to_json(self) -> dict[str, Any]:
        return {
            "manifest_format": self.manifest_format,
            "dataset": self.dataset,
            "schema_version": self.schema_version,
            "fps": self.fps,
            "joint_names": list(self.joint_names),
            "tables": {t: [vars(f) for f in files] for t, files in self.tables.items()},
            "field_docs": self.field_docs,
            "stats": {k: {"count": s.count, "mean": s.mean.tolist(), "std": s.std.tolist()}
                      for k, s in self.stats.items()},
            "rejects": self.rejects,
            "counts": self.counts,
            "config": to_jsonable(self.config),
            "config_hash": self.config_hash,
            "plan_hash": self.plan_hash,
            "extra": to_jsonable(self.extra),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Manifest:
        return cls(
            dataset=data["dataset"],
            schema_version=str(data["schema_version"]),
            fps=data["fps"],
            joint_names=tuple(data["joint_names"]),
            tables={t: [ShardFile(**f) for f in files] for t, files in data["tables"].items()},
            field_docs=data["field_docs"],
            stats={k: NormStats(int(s["count"]), np.asarray(s["mean"]), np.asarray(s["std"]))
                   for k, s in data["stats"].items()},
            rejects=data["rejects"],
            counts=data["counts"],
            config=data["config"],
            config_hash=data["config_hash"],
            plan_hash=data["plan_hash"],
            extra=data.get("extra", {}),
            manifest_format=int(data["manifest_format"]),
        )


def write_manifest(dataset_dir: Path, manifest: Manifest, stage: str = "") -> Path:
    """Atomically write the manifest (sorted keys, so the bytes are deterministic)."""
    return atomic_write_json(Path(dataset_dir) / manifest_name(stage), manifest.to_json())


def read_manifest_json(path: Path) -> dict[str, Any]:
    """The raw JSON of a manifest file; DatasetError naming the file if absent or unreadable."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: no manifest; the build did not finish (rerun it to resume)")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: not valid JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise DatasetError(f"{path}: not a manifest (a JSON object)")
    return data
