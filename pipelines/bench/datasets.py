"""`make datasets` measured fresh: a build of one scale into a new folder, the peak RSS of
every process (the parent in each stage, each worker of each dataset's stages), the wall time
of each stage, and the machine and its load while it ran (the load average sampled every
`load_every` seconds: on a shared machine the times are only as good as the load says).
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from contract.jsonable import canonical_json, to_jsonable
from pipelines.build.datasets import SCALES, SOURCES_MARKER, build_datasets
from pipelines.build.executor import ExecutorConfig

RSS_LIMIT_MIB = 1536  # issue 27: every build process under 1.5 GiB at paper scale


@dataclass(frozen=True)
class DatasetsBenchConfig:
    """One measured `make datasets` run.

    Args:
        data: a new (absent or empty) folder to build into.
        scale: the `make datasets` scale (see `pipelines.build.datasets.SCALES`).
        workers: build processes.
        sources: procedural sources of that scale written earlier (a `make datasets` folder's
            `sources/`): read instead of written into `data` (their time and memory are then
            not measured); None writes them.
        load_every: seconds between samples of the load average.
    """

    data: Path
    scale: str = "small"
    workers: int = 2
    sources: Path | None = None
    load_every: float = 10.0

    def __post_init__(self) -> None:
        if self.scale not in SCALES:
            raise ValueError(f"unknown scale {self.scale!r}; choose from {sorted(SCALES)}")
        if self.workers < 1 or self.load_every <= 0:
            raise ValueError("workers and load_every must be positive")


def machine() -> dict[str, Any]:
    """CPUs, memory and Python of this machine."""
    return {"cpus": os.cpu_count(), "memory_gib": round(_meminfo_kib("MemTotal") / 2**20, 1),
            "machine": platform.machine(), "python": platform.python_version()}


def _meminfo_kib(field: str) -> int:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith(f"{field}:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


class LoadSampler:
    """The 1-minute load average sampled every `every` seconds on a thread (`with` block)."""

    def __init__(self, every: float) -> None:
        self.every, self.samples = every, [os.getloadavg()[0]]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self.every):
            self.samples.append(os.getloadavg()[0])

    def __enter__(self) -> LoadSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.samples.append(os.getloadavg()[0])

    def summary(self) -> dict[str, float]:
        mean = sum(self.samples) / len(self.samples)
        return {"load1_start": round(self.samples[0], 2), "load1_end": round(self.samples[-1], 2),
                "load1_mean": round(mean, 2), "load1_max": round(max(self.samples), 2),
                "samples": len(self.samples)}


def _fresh(data: Path) -> None:
    if data.exists() and (not data.is_dir() or any(data.iterdir())):
        raise ValueError(f"{data}: not a new folder (the bench measures a fresh build); give an absent or empty one")


def _link_sources(data: Path, sources: Path, scale: str) -> None:
    """`data/sources` -> `sources`, when their marker says they are `scale`'s sources."""
    wanted = canonical_json(to_jsonable(SCALES[scale].sources))
    marker = Path(sources) / SOURCES_MARKER
    if not marker.is_file() or marker.read_text() != wanted:
        raise ValueError(f"{sources}: not the finished sources of scale {scale!r} (its {SOURCES_MARKER} differs)")
    data.mkdir(parents=True, exist_ok=True)
    (data / "sources").symlink_to(Path(sources).resolve(), target_is_directory=True)


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True, cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def process_rows(report: dict[str, Any]) -> list[dict[str, Any]]:
    """Every process's peak of a `build_datasets` report, one row each, largest first."""
    rows = []
    if "memory" in report["sources"]:
        rows.append({"dataset": "sources", "stage": "sources", "role": "parent",
                     **report["sources"]["memory"]["parent"]})
    for dataset in ("loco3dfront", "sampaug"):
        memory = report[dataset]["memory"]
        rows.append({"dataset": dataset, "stage": "all", "role": "parent", **memory["parent"]})
        rows += [{"dataset": dataset, "role": "worker", **worker} for worker in memory["workers"]]
    return sorted(rows, key=lambda r: -r["max_rss_mib"])


def bench_datasets(config: DatasetsBenchConfig) -> dict[str, Any]:
    """Build `config.scale` fresh into `config.data` and report time and memory per process."""
    data = Path(config.data)
    _fresh(data)
    if config.sources is not None:
        _link_sources(data, config.sources, config.scale)
    executor = ExecutorConfig(workers=config.workers, progress=False)
    started, commit = datetime.datetime.now().astimezone(), _commit()
    with LoadSampler(config.load_every) as load:
        report = build_datasets(data, SCALES[config.scale], executor, config.scale)
    rows = process_rows(report)
    largest = rows[0]["max_rss_mib"]
    return {
        "what": f"make datasets SCALE={config.scale} built fresh into a new folder, every process's peak RSS",
        "commit": commit, "date": started.isoformat(timespec="seconds"),
        "config": {**to_jsonable(config), "data": str(data)},
        "machine": {**machine(), "workers": config.workers}, "load": load.summary(),
        "sources_reused": config.sources is not None,
        "stage_seconds": {"sources": report["sources"].get("seconds", 0.0),
                          "loco3dfront": report["loco3dfront"]["seconds"],
                          "sampaug": report["sampaug"]["seconds"], "whole": report["seconds"]},
        "largest_process_max_rss_mib": largest, "rss_limit_mib": RSS_LIMIT_MIB,
        "every_process_under_limit": largest <= RSS_LIMIT_MIB,
        "processes": rows,
        "loco3dfront": {k: report["loco3dfront"][k] for k in ("pairs", "rooms", "rejects", "counts", "reused_shards")},
        "sampaug": {k: report["sampaug"][k] for k in ("interactions", "chairs", "rejects", "counts", "reused_shards")},
    }
