import json

import numpy as np
import pytest

from pipelines.bench.generate import bench_generate
from tests.pipelines.cli_helpers import assert_user_error, run


def test_bench_generate_times_and_scores_the_same_rooms_per_sampler_and_step_count(runs, house):
    path, future, _ = house
    result = bench_generate(runs, path.parent, future, motions=1, step_counts=(3, 2), room_sets=("default",),
                            samplers=("ddim", "ddpm"))
    entry = result["sets"]["default"]
    assert entry["motions"] == 1 and result["model_loading_s"] > 0
    assert {k for k in entry if k.endswith("_steps")} == {"ddim_3_steps", "ddim_2_steps", "ddpm_3_steps", "ddpm_2_steps"}
    # The same seat, and a different motion from each sampler.
    seats = {entry[key]["per_motion"][0]["metrics.interaction.seat_height_m"] for key in ("ddim_2_steps", "ddpm_2_steps")}
    assert len(seats) == 1
    assert entry["ddim_2_steps"]["per_motion"][0]["metrics.joins.navigation_to_interaction.joint_step_m"] != \
        entry["ddpm_2_steps"]["per_motion"][0]["metrics.joins.navigation_to_interaction.joint_step_m"]
    for key in ("ddim_3_steps", "ddpm_2_steps"):
        scored = entry[key]
        assert [f"{row['room']}:auto" for row in scored["per_motion"]] == entry["targets"]
        assert scored["mean"]["seconds.stages_total"] > 0
        assert "metrics.navigation.body_in_furniture.ratio" in scored["mean"]
        summary = scored["summary"]
        assert summary["runs"] == 1 and 0 <= summary["seated_on_target_rate"] <= 1
        assert summary["seat_inside_3cm_ratio_mean"] == scored["mean"]["metrics.interaction.penetration_ratio"]


def test_bench_generate_runs_the_held_out_rooms_at_their_seats_and_copies_the_contact_sheets(runs, house, tmp_path):
    path, future, _ = house
    result = bench_generate(runs, path.parent, future, step_counts=(2,), room_sets=("heldout",),
                            heldout=tmp_path / "rooms", per_room=1, sheets=tmp_path / "sheets")
    entry = result["sets"]["heldout"]
    summary = entry["ddim_2_steps"]["summary"]
    assert summary["rooms"] == summary["runs"] == entry["motions"] == 4
    assert all(not target.endswith(":auto") for target in entry["targets"])
    assert len(list((tmp_path / "sheets").glob("heldout_*.png"))) == 4
    # The video drawn for the sheets is not counted in the seconds per motion.
    rows = entry["ddim_2_steps"]["per_motion"]
    assert summary["video_seconds_mean"] > 0
    assert summary["seconds_per_motion_mean"] == pytest.approx(
        np.mean([r["seconds.total_without_model_loading"] - r["seconds.video"] for r in rows]))


def test_bench_generate_command_writes_its_json(runs, view_data, tmp_path, capsys):
    status, _, err = run(capsys, "bench-generate", "--runs", runs, "--data", view_data, "--out", tmp_path,
                         "--motions", "1", "--steps", "2", "--rooms", "default")
    assert status == 0, err
    written = json.loads((tmp_path / "generate.json").read_text())
    assert written["sets"]["default"]["ddim_2_steps"]["per_motion"]
    assert set(written["machine"]) == {"python", "cpus", "machine"}


def test_bench_generate_refuses_a_zero_count(runs, view_data, tmp_path, capsys):
    assert_user_error(capsys, ["bench-generate", "--runs", runs, "--data", view_data, "--out", tmp_path,
                               "--motions", "0"], "--motions 0", "> 0")
    assert_user_error(capsys, ["bench-generate", "--runs", runs, "--data", view_data, "--out", tmp_path,
                               "--per-room", "0"], "--per-room 0", "> 0")


def test_bench_generate_names_missing_runs(view_data, tmp_path, capsys):
    assert_user_error(capsys, ["bench-generate", "--runs", tmp_path / "none", "--data", view_data, "--out", tmp_path],
                      "--runs", "nav-scene/last.pt")


def test_bench_generate_runs_a_two_seat_plan_in_each_default_room(runs, house, tmp_path):
    path, future, _ = house
    result = bench_generate(runs, path.parent, future, motions=1, step_counts=(2,), room_sets=("plans",),
                            sheets=tmp_path / "sheets")
    entry = result["sets"]["plans"]
    assert (entry["motions"], entry["refused"]) == (1, 0)  # the fixture's living room has five seats
    run_ = entry["ddim_2_steps"]["per_motion"][0]
    assert [s["kind"] for s in run_["steps"]] == ["walk", "sit", "stand_up", "walk", "sit"]
    assert len(run_["target"].split("+")) == 2 and len(run_["joins"]) == 4
    summary = entry["ddim_2_steps"]["summary"]
    assert summary["runs"] == 1 and 0 <= summary["seats_reached_rate"] <= 1 and 0 <= summary["smooth_join_rate"] <= 1
    assert set(summary["seconds_per_step_mean"]) == {"walk", "sit", "stand_up"}
    assert all(v > 0 for v in summary["seconds_per_step_mean"].values())
    assert {p.name.endswith("_topdown.png") for p in (tmp_path / "sheets").glob("plans_*.png")} == {True, False}
