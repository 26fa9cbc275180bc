import json

from pipelines.bench.generate import bench_generate
from tests.pipelines.cli_helpers import assert_user_error, run


def test_bench_generate_times_and_scores_the_same_rooms_at_each_step_count(runs, house):
    path, future, _ = house
    result = bench_generate(runs, path.parent, future, motions=1, step_counts=(3, 2))
    assert result["motions"] == 1 and result["model_loading_s"] > 0
    for steps in (3, 2):
        entry = result[f"{steps}_steps"]
        assert [row["room"] for row in entry["per_motion"]] == result["rooms"]
        assert entry["mean"]["seconds.stages_total"] > 0
        assert "metrics.navigation.arrival_error_m" in entry["mean"]
        assert "metrics.interaction.penetration_ratio" in entry["mean"]


def test_bench_generate_command_writes_its_json(runs, view_data, tmp_path, capsys):
    status, _, err = run(capsys, "bench-generate", "--runs", runs, "--data", view_data, "--out", tmp_path,
                         "--motions", "1", "--steps", "2")
    assert status == 0, err
    written = json.loads((tmp_path / "generate.json").read_text())
    assert written["2_steps"]["per_motion"] and set(written["machine"]) == {"python", "cpus", "machine"}


def test_bench_generate_refuses_a_zero_count(runs, view_data, tmp_path, capsys):
    assert_user_error(capsys, ["bench-generate", "--runs", runs, "--data", view_data, "--out", tmp_path,
                               "--motions", "0"], "--motions 0", "> 0")


def test_bench_generate_names_missing_runs(view_data, tmp_path, capsys):
    assert_user_error(capsys, ["bench-generate", "--runs", tmp_path / "none", "--data", view_data, "--out", tmp_path],
                      "--runs", "nav-scene/last.pt")
