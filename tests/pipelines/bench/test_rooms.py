import math

import pytest

from pipelines.bench.rooms import bench_placement, bench_rooms

# Timings on shared cores vary: check what the benchmarks report and how their ratios are
# derived from the timings they report, not how fast anything ran.


def test_bench_rooms_reports_counts_and_a_rate_from_its_timing():
    result = bench_rooms(houses=1, seed=1)
    assert set(result) == {"rooms", "seconds", "rooms_per_s", "seconds_per_room", "skipped"}
    assert all(isinstance(v, float) for v in result.values())
    assert result["rooms"] >= 1 and result["seconds"] > 0 and result["skipped"] == 0
    assert result["rooms_per_s"] == pytest.approx(result["rooms"] / result["seconds"])
    assert result["seconds_per_room"] == pytest.approx(result["seconds"] / result["rooms"])


def test_bench_placement_speedup_is_the_ratio_of_its_two_reported_rates():
    result = bench_placement(houses=1, clips=1, seed=0, loop_candidates=20)
    assert set(result) == {
        "clips", "frames_per_clip", "rooms", "attempts", "accepted", "seconds", "seconds_per_attempt",
        "candidates_evaluated_per_s", "accepted_placements_per_s", "loop_candidates", "loop_seconds",
        "loop_candidates_per_s", "loop_valid", "speedup_candidates_per_s",
    }
    assert all(isinstance(v, float) and math.isfinite(v) for v in result.values())
    assert result["clips"] == 1 and result["loop_candidates"] == 20
    assert result["rooms"] >= 1 and result["attempts"] == result["clips"] * result["rooms"]
    assert 0 <= result["accepted"] <= result["attempts"] and 0 <= result["loop_valid"] <= 20
    assert result["seconds"] > 0 and result["loop_seconds"] > 0 and result["candidates_evaluated_per_s"] > 0
    assert result["seconds_per_attempt"] == pytest.approx(result["seconds"] / result["attempts"])
    assert result["loop_candidates_per_s"] == pytest.approx(result["loop_candidates"] / result["loop_seconds"])
    assert result["accepted_placements_per_s"] == pytest.approx(result["accepted"] / result["seconds"])
    assert result["speedup_candidates_per_s"] == pytest.approx(
        result["candidates_evaluated_per_s"] / result["loop_candidates_per_s"])
