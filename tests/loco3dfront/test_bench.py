from loco3dfront.bench import bench_rooms


def test_bench_rooms_reports_rate():
    result = bench_rooms(houses=1, seed=1)
    assert result["rooms"] >= 1 and result["rooms_per_s"] > 0 and result["skipped"] == 0
    assert result["seconds_per_room"] < 1.0
