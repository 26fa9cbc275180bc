import json

import pytest

from pipelines.bench.builds import bench_loco3dfront_build, bench_sampaug_build
from pipelines.bench.targets import BenchTargets
from tests.helpers import sources

SUMMARY = {
    "scale": "default", "seconds": 30.0, "workers": 2,
    "sampaug": {"seconds": 8.0, "counts": {"takes": 4, "fits": 40, "fits_accepted": 30},
                "interactions": {"train": 90, "test": 10}, "reused_shards": 0},
}
TARGETS = BenchTargets(loco3dfront_paper_motions=100, loco3dfront_paper_houses=10, loco3dfront_paper_minutes=3,
                       sampaug_paper_takes=8, sampaug_paper_minutes=4)


def test_loco3dfront_is_built_fresh_and_a_resumed_build_is_not_extrapolated(tmp_path):
    sources.write_houses(tmp_path, houses=2, seed=1)
    sources.write_locomotion(tmp_path, clips=3, seed=2)
    fresh = bench_loco3dfront_build(TARGETS, tmp_path, motions=3, workers=1)
    assert fresh["fresh_output"] and fresh["reused_shards"] == 0 and fresh["motions"] == 3
    assert fresh["rooms_seconds"] > 0 and fresh["pairs_seconds"] > 0 and fresh["cpu_seconds"] > 0
    assert fresh["paper_scale_estimate_minutes"] == pytest.approx(
        (fresh["seconds_per_house"] * 10 + fresh["seconds_per_motion"] * 100) / 60)
    out = tmp_path / "kept"
    bench_loco3dfront_build(TARGETS, tmp_path, motions=3, workers=1, out=out)
    resumed = bench_loco3dfront_build(TARGETS, tmp_path, motions=3, workers=1, out=out)
    assert not resumed["fresh_output"] and resumed["reused_shards"] > 0
    assert "paper_scale_estimate_minutes" not in resumed and "not all fresh work" in resumed["note"]


def test_sampaug_extrapolates_a_fresh_recorded_build_only(tmp_path):
    path = tmp_path / "datasets_summary.json"
    path.write_text(json.dumps(SUMMARY))
    aug = bench_sampaug_build(TARGETS, path)
    assert aug["seconds_per_take"] == 2.0 and aug["samples"] == 100 and aug["samples_per_take"] == 25.0
    assert aug["paper_scale_takes"] == 8 and aug["paper_scale_estimate_minutes"] == pytest.approx(16 / 60)
    assert aug["paper_scale_target_minutes"] == 4
    assert bench_sampaug_build(summary=path)["paper_scale_target_minutes"] == 20
    path.write_text(json.dumps({**SUMMARY, "sampaug": {**SUMMARY["sampaug"], "reused_shards": 3}}))
    assert "not all fresh work" in bench_sampaug_build(TARGETS, path)["note"]


def test_a_missing_build_says_what_to_run(tmp_path):
    assert "make datasets" in bench_loco3dfront_build(sources=tmp_path)["note"]
    path = tmp_path / "datasets_summary.json"
    path.write_text(json.dumps({k: v for k, v in SUMMARY.items() if k != "sampaug"}))
    assert "make datasets" in bench_sampaug_build(summary=path)["note"]
