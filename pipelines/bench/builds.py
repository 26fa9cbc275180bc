"""The dataset builds' wall times, as `make datasets` last recorded them, extrapolated to paper scale."""

from __future__ import annotations

import json
from pathlib import Path

from pipelines.bench.targets import BenchTargets

DATASETS_SUMMARY = Path("data") / "datasets_summary.json"
_NOT_BUILT = {"note": "run `make datasets` first; its summary holds the default build's wall time"}


def _summary(path: Path, dataset: str) -> dict | None:
    """The datasets summary when it holds `dataset`'s build, else None."""
    if not Path(path).is_file():
        return None
    report = json.loads(Path(path).read_text())
    return report if dataset in report else None


def bench_loco3dfront_build(targets: BenchTargets = BenchTargets(), summary: Path = DATASETS_SUMMARY) -> dict:
    """The default Loco-3D-FRONT build's wall time and the paper scale extrapolated per row."""
    report = _summary(summary, "loco3dfront")
    if report is None:
        return dict(_NOT_BUILT)
    loco = report["loco3dfront"]
    pairs = sum(loco["pairs"].values())
    per_row = loco["seconds"] / max(pairs, 1)
    rows = targets.loco3dfront_paper_rows
    return {"scale": report["scale"], "pairs": pairs, "build_seconds": loco["seconds"],
            "datasets_seconds": report["seconds"], "seconds_per_pair_row": per_row,
            "paper_scale_rows": rows, "paper_scale_estimate_minutes": per_row * rows / 60,
            "paper_scale_target_minutes": targets.loco3dfront_paper_minutes}


def bench_sampaug_build(targets: BenchTargets = BenchTargets(), summary: Path = DATASETS_SUMMARY) -> dict:
    """The default SAMP augmentation build's wall time and the paper scale extrapolated per take."""
    report = _summary(summary, "sampaug")
    if report is None:
        return dict(_NOT_BUILT)
    aug = report["sampaug"]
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
