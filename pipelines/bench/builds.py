"""The dataset builds' wall times extrapolated to paper scale: Loco-3D-FRONT built fresh from
`make datasets`' sources, the SAMP augmentation as `make datasets` last recorded it."""

from __future__ import annotations

import json
import os
import resource
import tempfile
import time
from pathlib import Path

from contract.manifest import manifest_name
from loco3dfront.build import LocoBuildConfig, house_items, motion_items
from pipelines.bench.targets import BenchTargets
from pipelines.build.executor import ExecutorConfig
from pipelines.build.loco3dfront import timed_build

DATASETS_SUMMARY = Path("data") / "datasets_summary.json"
SOURCES = Path("data") / "sources"
_NOT_BUILT = {"note": "run `make datasets` first (its sources, and its summary of the SAMP augmentation build)"}


def _summary(path: Path, dataset: str) -> dict | None:
    """The datasets summary when it holds `dataset`'s build, else None."""
    if not Path(path).is_file():
        return None
    report = json.loads(Path(path).read_text())
    return report if dataset in report else None


def _cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children (the pool's workers):
    on a shared machine, the work done, whatever the wall time."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def bench_loco3dfront_build(targets: BenchTargets = BenchTargets(), sources: Path = SOURCES, motions: int = 48,
                            workers: int = 2, out: Path | None = None) -> dict:
    """A fresh Loco-3D-FRONT build of the first `motions` motions of `make datasets`' sources,
    its stages' wall times and the paper scale extrapolated per house (rooms) and per motion
    (pairs). It builds into a new temporary folder (or `out`); a build that reused complete
    shards is reported but not extrapolated."""
    sources = Path(sources)
    if not (sources / "HumanML3D").is_dir():
        return dict(_NOT_BUILT)
    with tempfile.TemporaryDirectory(prefix="bench-loco3dfront-") as tmp:
        target = Path(out) if out is not None else Path(tmp) / "loco3dfront"
        config = LocoBuildConfig(humanml3d=str(sources / "HumanML3D"), front=str(sources / "3D-FRONT"),
                                 future=str(sources / "3D-FUTURE-model"), out=str(target), max_motions=motions)
        load, cpu, start = os.getloadavg()[0], _cpu_seconds(), time.time()
        summary = timed_build(config, ExecutorConfig(workers=workers, progress=False), allow_empty=True)
        rooms_seconds = (target / manifest_name("rooms")).stat().st_mtime - start
        cpu = _cpu_seconds() - cpu
        planned = sum(len(ids) for ids in motion_items(config).items.values())
        houses = sum(len(ids) for ids in house_items(config).values())
    counts = summary["counts"]
    report = {"fresh_output": summary["reused_shards"] == 0, "reused_shards": summary["reused_shards"],
              "workers": workers, "houses": houses, "motions": planned, "pairs": sum(summary["pairs"].values()),
              "rooms_per_placed_clip": sum(summary["pairs"].values()) / 2 / max(counts.get("clips_placed", 1), 1),
              "rejects": summary["rejects"], "build_seconds": summary["seconds"],
              "rooms_seconds": round(rooms_seconds, 1), "pairs_seconds": round(summary["seconds"] - rooms_seconds, 1),
              "cpu_seconds": round(cpu, 1), "load_average_before": load,
              "paper_scale_houses": targets.loco3dfront_paper_houses,
              "paper_scale_motions": targets.loco3dfront_paper_motions,
              "paper_scale_target_minutes": targets.loco3dfront_paper_minutes}
    if not report["fresh_output"]:
        return {**report, "note": "the build resumed complete shards: its time is not all fresh work, "
                "so no paper-scale estimate (bench into a new folder)"}
    per_house, per_motion = rooms_seconds / max(houses, 1), report["pairs_seconds"] / max(planned, 1)
    estimate = per_house * targets.loco3dfront_paper_houses + per_motion * targets.loco3dfront_paper_motions
    return {**report, "seconds_per_house": per_house, "seconds_per_motion": per_motion,
            "paper_scale_estimate_minutes": estimate / 60}


def bench_sampaug_build(targets: BenchTargets = BenchTargets(), summary: Path = DATASETS_SUMMARY) -> dict:
    """The default SAMP augmentation build's wall time and the paper scale extrapolated per take."""
    report = _summary(summary, "sampaug")
    if report is None:
        return dict(_NOT_BUILT)
    aug = report["sampaug"]
    if aug.get("reused_shards") != 0:
        return {"reused_shards": aug.get("reused_shards"),
                "note": "the last `make datasets` resumed complete SAMP augmentation shards (or did not say): "
                "its time is not all fresh work, so no paper-scale estimate (rerun it into a new DATA folder)"}
    counts = aug["counts"]
    takes = max(counts.get("takes", 0), 1)
    per_take = aug["seconds"] / takes
    paper_takes = targets.sampaug_paper_takes
    return {"scale": report["scale"], "takes": counts.get("takes", 0), "samples": sum(aug["interactions"].values()),
            "fits": counts.get("fits", 0), "fits_accepted": counts.get("fits_accepted", 0),
            "build_seconds": aug["seconds"], "workers": report.get("workers"), "seconds_per_take": per_take,
            "samples_per_take": sum(aug["interactions"].values()) / takes,
            "paper_scale_takes": paper_takes, "paper_scale_estimate_minutes": per_take * paper_takes / 60,
            "paper_scale_target_minutes": targets.sampaug_paper_minutes}
