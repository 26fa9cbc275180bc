"""What a data engineer sees after a build."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from contract.manifest import Manifest
from pipelines.build.markers import COMPLETE_DIR
from pipelines.build.memory import peak_rss_bytes, process_peaks, reset_peak


class EmptyBuildError(RuntimeError):
    """A build wrote no row of its main table."""


def build_summary(manifest: Manifest, seconds: float, tables: tuple[str, ...]) -> dict:
    """What a data engineer wants to see after a build: rows of `tables` per split, how the
    splits were decided (the manifest's `extra["splits"]`), rejects and counters summed over
    splits, wall time."""
    totals: dict[str, dict[str, int]] = {"rejects": {}, "counts": {}}
    for key, per_split in (("rejects", manifest.rejects), ("counts", manifest.counts)):
        for split_counts in per_split.values():
            for name, value in split_counts.items():
                totals[key][name] = totals[key].get(name, 0) + value
    return {
        "dataset": manifest.dataset,
        **{table: {s: manifest.num_rows(table, s) for s in manifest.splits()} for table in tables},
        **({"splits": manifest.extra["splits"]} if "splits" in manifest.extra else {}),
        "rejects": dict(sorted(totals["rejects"].items())),
        "counts": dict(sorted(totals["counts"].items())),
        "seconds": round(seconds, 1),
    }


def require_rows(summary: dict, table: str, out: Path) -> None:
    """EmptyBuildError naming the folder and the counted reasons when `table` has no rows."""
    if sum(summary[table].values()) > 0:
        return
    reasons = ", ".join(f"{k}: {v}" for k, v in summary["rejects"].items()) or "no rejects"
    counts = ", ".join(f"{k}: {v}" for k, v in summary["counts"].items()) or "none"
    raise EmptyBuildError(f"{out}: the build wrote no {table} rows (rejects {reasons}; counts {counts}); "
                          "fix the inputs, or pass --allow-empty to keep an empty dataset")


def completed_shards(out: Path) -> int:
    """Completion markers (all stages) in a dataset folder: the shards a rerun would keep."""
    return sum(1 for _ in (Path(out) / COMPLETE_DIR).rglob("*-of-*.json"))


def timed_summary(build: Callable[..., Manifest], config: Any, executor: Any, tables: tuple[str, ...],
                  allow_empty: bool = False) -> dict:
    """Run `build(config, executor, processes)` and return its summary of `tables`, with
    `reused_shards` (shards already complete before it ran, so its seconds are not all fresh
    work) and `memory` (the peak RSS of this process during the build and of each worker
    process, `pipelines.build.memory.process_peaks`); EmptyBuildError (with the reasons
    counted) when the first table got no rows, unless `allow_empty`."""
    reused = 0 if executor.overwrite else completed_shards(Path(config.out))
    processes: list[dict] = []
    reset_peak()
    start = time.perf_counter()
    summary = build_summary(build(config, executor, processes), time.perf_counter() - start, tables)
    summary["reused_shards"] = reused
    summary["memory"] = process_peaks(processes, peak_rss_bytes())
    if not allow_empty:
        require_rows(summary, tables[0], Path(config.out))
    return summary
