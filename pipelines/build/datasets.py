"""`make datasets`: procedural sources in the real formats, then the dataset builds on them."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from contract.atomic import atomic_write_json, atomic_write_text
from contract.jsonable import canonical_json, to_jsonable
from loco3dfront.build import LocoBuildConfig
from loco3dfront.pairs import PairConfig
from loco3dfront.procedural import ProceduralConfig, generate_dataset
from motion.synth.dataset import SynthConfig, write_synthetic_dataset
from pipelines.build.executor import ExecutorConfig
from pipelines.build.loco3dfront import timed_build
from pipelines.build.memory import peak_rss_bytes, process_peaks, reset_peak
from pipelines.build.sampaug import timed_build as timed_sampaug_build
from sampaug.build import SampAugBuildConfig
from sampaug.chairs import write_procedural_chairs


@dataclass(frozen=True)
class SourcesConfig:
    """Sizes of the procedural sources."""

    clips: int
    takes: int
    houses: int
    chairs: int
    seed: int = 0


@dataclass(frozen=True)
class DatasetsConfig:
    """One `make datasets` run: sources, then Loco-3D-FRONT, then the SAMP augmentation."""

    sources: SourcesConfig
    rooms_per_clip: int = 10
    motions_per_shard: int = 24


SCALES: dict[str, DatasetsConfig] = {
    "default": DatasetsConfig(SourcesConfig(clips=300, takes=6, houses=40, chairs=48)),
    "small": DatasetsConfig(SourcesConfig(clips=40, takes=3, houses=8, chairs=16), rooms_per_clip=4),
    # The paper: ~9.5k locomotion clips x ~10 rooms, mirrored; 80 SAMP sitting takes x ~200
    # sub-sequences (with mirrors) on chairs drawn from 3D-FUTURE.
    "paper": DatasetsConfig(SourcesConfig(clips=9500, takes=80, houses=1200, chairs=240), motions_per_shard=64),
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
    write_synthetic_dataset(SynthConfig(root, config.clips, config.takes, config.seed))
    houses = generate_dataset(root, config.houses, config.seed, ProceduralConfig())
    # After the houses: their generator rewrites model_info.json, the chairs' merges into it.
    chairs = write_procedural_chairs(root / "3D-FUTURE-model", config.chairs, config.seed)
    atomic_write_text(marker, wanted)
    return {"sources": "written", "dir": str(root), "houses": houses.houses, "rooms": houses.rooms,
            "chairs": len(chairs), "seconds": round(time.perf_counter() - start, 1)}


def build_datasets(data: Path, config: DatasetsConfig, executor: ExecutorConfig, scale: str = "") -> dict:
    """Sources into `data/sources/`, Loco-3D-FRONT into `data/loco3dfront/`, the SAMP
    augmentation into `data/sampaug/`; writes and returns a summary (`datasets_summary.json`,
    with the resolved config and the peak RSS of this process in each stage and of each worker)."""
    data = Path(data)
    start = time.perf_counter()
    sources = data / "sources"
    reset_peak()
    report = {"scale": scale, "workers": executor.workers, "config": to_jsonable(config),
              "sources": write_sources(sources, config.sources)}
    report["sources"]["memory"] = process_peaks([], peak_rss_bytes())
    loco = LocoBuildConfig(
        humanml3d=str(sources / "HumanML3D"), front=str(sources / "3D-FRONT"),
        future=str(sources / "3D-FUTURE-model"), out=str(data / "loco3dfront"),
        seed=config.sources.seed, motions_per_shard=config.motions_per_shard,
        pairs=PairConfig(rooms_per_clip=config.rooms_per_clip),
    )
    report["loco3dfront"] = timed_build(loco, executor)
    augmentation = SampAugBuildConfig(samp=str(sources / "SAMP"), future=str(sources / "3D-FUTURE-model"),
                                      out=str(data / "sampaug"), seed=config.sources.seed)
    report["sampaug"] = timed_sampaug_build(augmentation, executor)
    report["seconds"] = round(time.perf_counter() - start, 1)
    atomic_write_json(data / "datasets_summary.json", report, sort_keys=False)
    return report
