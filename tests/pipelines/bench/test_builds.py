import json

import pytest

from pipelines.bench.builds import bench_loco3dfront_build, bench_sampaug_build
from pipelines.bench.targets import BenchTargets

SUMMARY = {
    "scale": "default", "seconds": 30.0, "workers": 2,
    "loco3dfront": {"seconds": 20.0, "pairs": {"train": 80, "test": 20}},
    "sampaug": {"seconds": 8.0, "counts": {"takes": 4, "fits": 40, "fits_accepted": 30},
                "interactions": {"train": 90, "test": 10}},
}


def test_builds_extrapolate_to_the_paper_scale_of_their_targets(tmp_path):
    path = tmp_path / "datasets_summary.json"
    path.write_text(json.dumps(SUMMARY))
    targets = BenchTargets(loco3dfront_paper_rows=1000, loco3dfront_paper_minutes=3,
                           sampaug_paper_takes=8, sampaug_paper_minutes=4)
    loco = bench_loco3dfront_build(targets, path)
    assert loco["seconds_per_pair_row"] == pytest.approx(0.2)
    assert loco["paper_scale_rows"] == 1000 and loco["paper_scale_estimate_minutes"] == pytest.approx(200 / 60)
    assert loco["paper_scale_target_minutes"] == 3
    aug = bench_sampaug_build(targets, path)
    assert aug["seconds_per_take"] == 2.0 and aug["samples"] == 100 and aug["samples_per_take"] == 25.0
    assert aug["paper_scale_takes"] == 8 and aug["paper_scale_estimate_minutes"] == pytest.approx(16 / 60)
    assert aug["paper_scale_target_minutes"] == 4


def test_defaults_are_the_paper_targets(tmp_path):
    path = tmp_path / "datasets_summary.json"
    path.write_text(json.dumps(SUMMARY))
    assert bench_loco3dfront_build(summary=path)["paper_scale_target_minutes"] == 15
    assert bench_sampaug_build(summary=path)["paper_scale_target_minutes"] == 20


def test_a_missing_build_says_what_to_run(tmp_path):
    assert "make datasets" in bench_loco3dfront_build(summary=tmp_path / "none.json")["note"]
    path = tmp_path / "datasets_summary.json"
    path.write_text(json.dumps({k: v for k, v in SUMMARY.items() if k != "sampaug"}))
    assert "make datasets" in bench_sampaug_build(summary=path)["note"]
