"""The benchmarks `make bench` runs, at the sizes it runs them, and the JSON files they write."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

from contract.atomic import atomic_write_json
from pipelines.bench.targets import BenchTargets

# Each benchmark's module is imported when it runs: `--only motion` loads no torch, and the
# fitting benchmark's spawned workers import this package.


def bench_motion(targets: BenchTargets) -> dict:
    from pipelines.bench.motion import bench_motion as run  # noqa: PLC0415

    return run(clips=100)


def bench_rooms(targets: BenchTargets) -> dict:
    from pipelines.bench.rooms import bench_rooms as run  # noqa: PLC0415

    return run(houses=12)


def bench_placement(targets: BenchTargets) -> dict:
    from pipelines.bench.rooms import bench_placement as run  # noqa: PLC0415

    return run(houses=8, clips=6)


def bench_loco3dfront_build(targets: BenchTargets) -> dict:
    from pipelines.bench.builds import bench_loco3dfront_build as run  # noqa: PLC0415

    return run(targets)


def bench_fitting(targets: BenchTargets) -> dict:
    from pipelines.bench.fitting import bench_take_fitting as run  # noqa: PLC0415

    return run(num_chairs=8)


def bench_sampaug_build(targets: BenchTargets) -> dict:
    from pipelines.bench.builds import bench_sampaug_build as run  # noqa: PLC0415

    return run(targets)


def bench_datasets_memory(targets: BenchTargets) -> dict:
    import tempfile  # noqa: PLC0415

    from pipelines.bench.datasets import DatasetsBenchConfig, bench_datasets  # noqa: PLC0415

    with tempfile.TemporaryDirectory(prefix="bench-datasets-") as tmp:
        return bench_datasets(DatasetsBenchConfig(Path(tmp) / "data", scale="small", workers=2))


def bench_model(targets: BenchTargets) -> dict:
    from pipelines.bench.model import run_all  # noqa: PLC0415

    return run_all(None, "small", "hash", targets=targets)


def bench_body_model(targets: BenchTargets) -> dict:
    from pipelines.bench.model import run_body  # noqa: PLC0415

    return run_body("small", "hash")


BENCHMARKS: dict[str, Callable[[BenchTargets], dict]] = {
    "motion": bench_motion,
    "rooms": bench_rooms,
    "placement": bench_placement,
    "loco3dfront_build": bench_loco3dfront_build,
    "fitting": bench_fitting,
    "sampaug_build": bench_sampaug_build,
    "datasets_memory": bench_datasets_memory,
    "model": bench_model,
    "body_model": bench_body_model,
}


def machine_info() -> dict:
    """What a benchmark ran on."""
    return {"python": platform.python_version(), "cpus": os.cpu_count(), "machine": platform.machine()}


def run_benchmarks(out: Path, only: list[str] | None = None, targets: BenchTargets = BenchTargets()) -> dict:
    """Run the named benchmarks (all by default) and write `out/<name>.json` for each."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = only or list(BENCHMARKS)
    unknown = sorted(set(names) - set(BENCHMARKS))
    if unknown:
        raise ValueError(f"unknown benchmarks {unknown}; choose from {sorted(BENCHMARKS)}")
    machine = machine_info()
    results = {}
    for name in names:
        start = time.perf_counter()
        result = BENCHMARKS[name](targets)
        results[name] = {**result, "bench_seconds": time.perf_counter() - start, "machine": machine}
        atomic_write_json(out / f"{name}.json", results[name])
    return results
