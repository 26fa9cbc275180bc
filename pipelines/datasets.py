"""`make datasets`: procedural sources in the real formats, then the dataset builds on them."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from loco3dfront.build import BuildConfig
from loco3dfront.pairs import PairConfig
from loco3dfront.procedural import ProceduralConfig, generate_dataset
from pipelines.executor import ExecutorConfig
from pipelines.loco3dfront_build import timed_build
from pipelines.manifest import canonical_json, to_jsonable


@dataclass(frozen=True)
class SourcesConfig:
    """Sizes of the procedural sources."""

    clips: int
    takes: int
    houses: int
    seed: int = 0


@dataclass(frozen=True)
class DatasetsConfig:
    """One `make datasets` run: sources, then Loco-3D-FRONT."""

    sources: SourcesConfig
    rooms_per_clip: int = 10
    motions_per_shard: int = 24


SCALES: dict[str, DatasetsConfig] = {
    "default": DatasetsConfig(SourcesConfig(clips=300, takes=4, houses=40)),
    "small": DatasetsConfig(SourcesConfig(clips=40, takes=2, houses=8), rooms_per_clip=4),
    # The paper: ~9.5k locomotion clips x ~10 rooms, mirrored; 80 SAMP sitting takes.
    "paper": DatasetsConfig(SourcesConfig(clips=9500, takes=80, houses=1200), motions_per_shard=64),
}

SOURCES_MARKER = "_sources.json"


def write_sources(root: Path, config: SourcesConfig) -> dict:
    """Write (or keep, when a marker says they match) the procedural sources under `root`."""
    marker = root / SOURCES_MARKER
    wanted = canonical_json(to_jsonable(config))
    if marker.is_file() and marker.read_text() == wanted:
        return {"sources": "up to date", "dir": str(root)}
    root.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "motion", "synth", "--out", str(root), "--clips", str(config.clips),
         "--takes", str(config.takes), "--seed", str(config.seed)],
        check=True,
    )
    houses = generate_dataset(root, config.houses, config.seed, ProceduralConfig())
    marker.write_text(wanted)
    return {"sources": "written", "dir": str(root), "houses": houses.houses, "rooms": houses.rooms,
            "seconds": round(time.perf_counter() - start, 1)}


def build_datasets(data: Path, scale: str, workers: int, backend: str = "local",
                   address: str | None = None) -> dict:
    """Sources into `data/sources/`, Loco-3D-FRONT into `data/loco3dfront/`; returns a summary."""
    if scale not in SCALES:
        raise ValueError(f"unknown SCALE {scale!r}; choose one of {sorted(SCALES)}")
    config = SCALES[scale]
    data = Path(data)
    start = time.perf_counter()
    sources = data / "sources"
    report = {"scale": scale, "sources": write_sources(sources, config.sources)}
    loco = BuildConfig(
        humanml3d=str(sources / "HumanML3D"), front=str(sources / "3D-FRONT"),
        future=str(sources / "3D-FUTURE-model"), out=str(data / "loco3dfront"),
        seed=config.sources.seed, motions_per_shard=config.motions_per_shard,
        pairs=PairConfig(rooms_per_clip=config.rooms_per_clip),
    )
    executor = ExecutorConfig(backend=backend, workers=workers, address=address)
    report["loco3dfront"] = timed_build(loco, executor)
    report["seconds"] = round(time.perf_counter() - start, 1)
    (data / "datasets_summary.json").write_text(json.dumps(report, indent=1) + "\n")
    return report
