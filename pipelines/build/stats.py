"""Normalisation statistics: per-dimension mean/std merged across shards.

Each shard contributes a partial `(count, mean, M2)` (M2 = sum of squared deviations from the
mean); partials are combined with the parallel update of Chan, Golub & LeVeque (1979), so the
result depends on shard boundaries only through float rounding.
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq


@dataclass(frozen=True)
class RunningStats:
    """Partial statistics of `count` samples of a `dim`-vector (float64 accumulators)."""

    count: int
    mean: np.ndarray
    m2: np.ndarray

    def __post_init__(self) -> None:
        mean = np.asarray(self.mean, dtype=np.float64)
        m2 = np.asarray(self.m2, dtype=np.float64)
        if mean.ndim != 1 or mean.shape != m2.shape:
            raise ValueError(f"mean {mean.shape} and m2 {m2.shape} must be equal 1-D shapes")
        if self.count < 0:
            raise ValueError(f"count must be >= 0, got {self.count}")
        object.__setattr__(self, "count", int(self.count))
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "m2", m2)

    @property
    def dim(self) -> int:
        return int(self.mean.shape[0])

    @classmethod
    def empty(cls, dim: int) -> RunningStats:
        return cls(0, np.zeros(dim), np.zeros(dim))

    @classmethod
    def from_samples(cls, samples: np.ndarray) -> RunningStats:
        """Statistics of the rows of a `(num_samples, dim)` array (two-pass, float64)."""
        x = np.asarray(samples, dtype=np.float64)
        if x.ndim != 2:
            raise ValueError(f"samples must be (num_samples, dim), got shape {x.shape}")
        if x.shape[0] == 0:
            return cls.empty(x.shape[1])
        mean = x.mean(axis=0)
        return cls(x.shape[0], mean, ((x - mean) ** 2).sum(axis=0))

    @classmethod
    def coerce(cls, value: RunningStats | tuple[Any, Any, Any]) -> RunningStats:
        """Accept a RunningStats or the plain `(count, mean, M2)` tuple a shard function returns."""
        if isinstance(value, RunningStats):
            return value
        count, mean, m2 = value
        return cls(int(count), mean, m2)

    def merge(self, other: RunningStats) -> RunningStats:
        """The statistics of both sample sets together (Chan et al. pairwise update)."""
        if other.dim != self.dim:
            raise ValueError(f"cannot merge stats of dim {self.dim} and {other.dim}")
        if other.count == 0:
            return self
        if self.count == 0:
            return other
        total = self.count + other.count
        delta = other.mean - self.mean
        mean = self.mean + delta * (other.count / total)
        m2 = self.m2 + other.m2 + delta**2 * (self.count * other.count / total)
        return RunningStats(total, mean, m2)

    def std(self) -> np.ndarray:
        """Population standard deviation (ddof=0, as `np.std` and HumanML3D use)."""
        if self.count == 0:
            raise ValueError("std of zero samples is undefined")
        return np.sqrt(self.m2 / self.count)

    def to_json(self) -> dict[str, Any]:
        """Exact JSON form (Python floats round-trip through `json`)."""
        return {"count": self.count, "mean": self.mean.tolist(), "m2": self.m2.tolist()}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunningStats:
        return cls(int(data["count"]), data["mean"], data["m2"])


def merge_all(parts: Iterable[RunningStats]) -> RunningStats | None:
    """Fold partials in the given order; None when there are none."""
    total: RunningStats | None = None
    for part in parts:
        total = part if total is None else total.merge(part)
    return total


def column_samples(table: pa.Table, column: str, dim: int) -> np.ndarray:
    """A flat list<float> column (rows of `frames x dim` values) as a `(total_frames, dim)` array."""
    values = pc.list_flatten(table.column(column)).to_numpy(zero_copy_only=False)
    if values.size % dim:
        raise ValueError(f"column {column!r}: {values.size} values are not a multiple of dim {dim}")
    return values.reshape(-1, dim)


_BLOCK_FRAMES = 4096


def _sequential_sum(total: np.ndarray | None, rows: np.ndarray) -> np.ndarray:
    """`total` plus the sum of `rows` over axis 0, added in row order: the same float sum as
    one `sum(axis=0)` over all the rows at once (numpy adds the rows of a C-ordered array one
    after another along axis 0), so chunked statistics equal the whole array's bit for bit."""
    if total is not None:
        rows = np.concatenate([total[None], rows])
    return rows.sum(axis=0)


def file_stats(path: Path, column: str, dim: int) -> RunningStats:
    """`RunningStats.from_samples` of a flat list<float> column of a Parquet file (rows of
    `frames x dim` values), read one row group at a time in two passes (mean, then squared
    deviations): the same numbers as on the whole column, without holding it."""
    parquet = pq.ParquetFile(path)
    count, total = 0, None
    for samples in _row_group_samples(parquet, column, dim):
        count += len(samples)
        total = _sequential_sum(total, samples)
    if total is None or count == 0:
        return RunningStats.empty(dim)
    mean = total / count
    m2 = None
    for samples in _row_group_samples(parquet, column, dim):
        m2 = _sequential_sum(m2, (samples - mean) ** 2)
    return RunningStats(count, mean, m2)


def _row_group_samples(parquet: pq.ParquetFile, column: str, dim: int) -> Iterator[np.ndarray]:
    """The samples of `column` in file order, as float64 `(frames, dim)` blocks of at most
    `_BLOCK_FRAMES` frames (empty ones skipped): a few MiB at a time, not a row group's worth."""
    for group in range(parquet.num_row_groups):
        samples = column_samples(parquet.read_row_group(group, columns=[column]), column, dim)
        for start in range(0, len(samples), _BLOCK_FRAMES):
            yield samples[start:start + _BLOCK_FRAMES].astype(np.float64)
