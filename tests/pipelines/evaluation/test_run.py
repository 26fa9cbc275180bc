"""`make eval` on tiny procedural data: tiny runs of the four stages and a tiny evaluator."""

import dataclasses
import json
import shlex
import shutil

import pytest
import torch

from model.evaluator.net import EvaluatorConfig, EvaluatorNetConfig, EvaluatorTrainConfig
from model.evaluator.train import train_evaluator
from model.synthetic import SyntheticConfig, write_synthetic_dataset, write_synthetic_interactions
from pipelines.cli.main import build_parser, main
from pipelines.cli.models import stage_config
from pipelines.evaluation.report import mean_interval
from pipelines.evaluation.rows import EXTRA_RUNS, table_rows, train_command
from pipelines.evaluation.run import EvalConfig, SampleCache, run_eval
from model.stages.train import train
from tests.helpers.tiny_runs import train_tiny_runs
from tests.model.conftest import _tiny_config


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """A data root with 32 short test pairs and 32 test interactions, the four tiny stages, a tiny
    nav-body (Table 4's full-body representation) and a tiny evaluator."""
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("eval")
    data = root / "data"
    short = {"min_frames": 20, "max_frames": 30}
    write_synthetic_dataset(data / "loco3dfront", SyntheticConfig(pairs_per_split=(8, 2, 32), shards_per_split=1,
                                                                  **short))
    write_synthetic_interactions(data / "sampaug", SyntheticConfig(pairs_per_split=(6, 2, 32), **short))
    runs = train_tiny_runs(data, root / "runs", max_frames=32, known_relative=False)
    nav_body = _tiny_config("nav-body")
    nav_body.train.steps = 2
    train(nav_body, data, runs / "nav-body")  # on the frozen RUNS/body-base
    cfg = EvaluatorConfig(EvaluatorNetConfig(latent_dim=16, model_dim=32, num_layers=1, num_heads=2, ff_dim=64,
                                             text_hidden=64, dropout=0.0, max_frames=80),
                          EvaluatorTrainConfig(steps=2, batch_size=32, warmup_steps=1, retrieval_repeats=1),
                          text_encoder="hash:64")
    train_evaluator(cfg, data, runs / "evaluator")
    return data, runs


def _metrics(result):
    return {name: {row["row"]: row.get("metrics") for row in rows} for name, rows in result["tables"].items()}


def _rows(result, table):
    return {row["row"]: row for row in result["tables"][table]}


def test_eval_writes_the_tables_and_a_rerun_reproduces_them(setup, tmp_path):
    data, runs = setup
    reports = tmp_path / "reports"
    # A pull of 2 * 2 / n of the miss per step (n: 20 to 30 frames), so that the pelvis keeps some.
    cfg = EvalConfig(seeds=2, sample_steps=2, workers=1, repeats=2, figure_pairs=2, trajectory_weight=2.0)
    result = run_eval(data, runs, reports, cfg, "test")
    assert json.loads((reports / "tables.json").read_text()) == result
    nav = _rows(result, "table1_navigation")
    assert nav["nav-scene-guided"]["status"] == "run"
    one_stage = nav["nav-scene-one-stage"]
    assert one_stage["status"] == "not run" and "no checkpoint" in one_stage["reason"]
    assert "--one-stage" in one_stage["train_command"]
    for key in ("nav-base", "nav-scene", "nav-base-guided"):
        row = nav[key]
        assert row["samples"] == 32 and row["seeds"] == [0, 1] and "--sample-steps 2" in row["command"]
        assert set(row["metrics"]) >= {"position_error_m", "collision_ratio", "fid", "r_precision_top3", "diversity",
                                       "foot_skating_ratio"}
        assert len(row["metrics"]["fid"]["per_seed"]) == 2
    assert "--goal-weight 30.0" in nav["nav-base-guided"]["command"]
    assert nav["ground-truth-nav"]["metrics"]["position_error_m"]["mean"] == pytest.approx(0.0, abs=1e-5)
    interaction = _rows(result, "table2_interaction")
    assert interaction["body-object-guided"]["status"] == "run"
    assert "--penetration-weight 1.0" in interaction["body-object-guided"]["command"]
    assert 0.0 <= interaction["body-base"]["metrics"]["penetration_ratio"]["mean"] <= 1.0
    ablations = _rows(result, "table4_ablations")
    assert ablations["nav-base-no-known-relative"]["status"] == "not run"
    # Table 4's "Ours" is Table 1's nav-scene row, its samples and numbers.
    assert ablations["table4-nav-scene"]["metrics"] == nav["nav-scene"]["metrics"]
    assert ablations["table4-nav-scene"]["command"] == nav["nav-scene"]["command"]
    guide = ablations["nav-scene-guide-lift"]
    assert guide["status"] == "run" and guide["samples"] == 32
    assert "--inpainting guide --trajectory-weight 2.0" in guide["command"]
    assert "samples/nav-scene/seed-S.parquet" in guide["command"]
    # Scored on the bodies' own pelvis, which leaves the path it was lifted along.
    assert guide["metrics"]["mean_pelvis_distance_m"]["mean"] > 1e-3
    assert guide["metrics"]["arrival_position_error_m"] != nav["nav-scene"]["metrics"]["arrival_position_error_m"]
    assert set(guide["metrics"]) >= {"position_error_m", "collision_ratio", "fid", "r_precision_top3", "diversity",
                                     "foot_skating_ratio"}
    body = ablations["nav-body"]
    assert body["status"] == "run" and body["samples"] == 32 and "--bodies-out" in body["command"]
    assert "sample --checkpoint " + str(runs / "nav-body" / "last.pt") in body["command"]
    assert set(body["metrics"]) >= {"position_error_m", "arrival_position_error_m", "collision_ratio", "fid",
                                    "r_precision_top3", "diversity", "foot_skating_ratio"}
    assert body["metrics"]["position_error_m"]["mean"] > 1e-3  # the network's own last frame, not the imposed goal
    assert set(result["sanity"]) == {"table1_navigation", "table2_interaction"}
    markdown = (reports / "tables.md").read_text()
    assert "not run: no checkpoint" in markdown and "R-prec. top-3" in markdown
    assert "pelvis off its path" in markdown and "Ours (OmniControl in-painting" in markdown
    assert result["sanity"]["table2_interaction"]["ground_truth_half_fid"] >= 0.0
    assert (reports / "figures" / "topdown.png").stat().st_size > 0
    cached = reports / "samples" / "nav-scene" / "seed-1-lift.parquet"
    guided = reports / "samples" / "nav-scene-guide-lift" / "seed-1-lift.parquet"
    stamps = [cached.stat().st_mtime_ns, guided.stat().st_mtime_ns]
    again = run_eval(data, runs, reports, cfg, "test")
    assert again["tables"] == result["tables"]
    assert [cached.stat().st_mtime_ns, guided.stat().st_mtime_ns] == stamps
    # Another trajectory weight lifts the guide row again, and only it.
    reweighted = SampleCache(reports, runs, dataclasses.replace(cfg, trajectory_weight=5.0))
    rows = {r.key: r for r in table_rows(runs)["table4_ablations"] + table_rows(runs)["table1_navigation"]}
    assert reweighted.prepare(rows["nav-scene"]) == [] and reweighted.prepare(rows["nav-scene-guide-lift"]) == [0, 1]
    # Sampled afresh (no cache) with the same seeds: the same numbers (the commands name the
    # other folder).
    fresh = run_eval(data, runs, tmp_path / "fresh", cfg, "test")
    assert _metrics(fresh) == _metrics(result)


def test_changed_settings_or_weights_drop_a_rows_cached_samples(setup, tmp_path):
    data, runs = setup
    runs_copy = tmp_path / "runs"
    shutil.copytree(runs / "body-base", runs_copy / "body-base")
    row = next(r for r in table_rows(runs_copy)["table2_interaction"] if r.key == "body-base")
    cfg = EvalConfig(seeds=2, sample_steps=2)
    cache = SampleCache(tmp_path / "reports", runs_copy, cfg)
    assert cache.prepare(row) == [0, 1]
    cache.path(row, 0).write_bytes(b"stand-in")
    assert cache.prepare(row) == [1]
    cfg.sample_steps = 3
    assert cache.prepare(row) == [0, 1] and not cache.path(row, 0).exists()
    cache.path(row, 0).write_bytes(b"stand-in")
    (runs_copy / "body-base" / "last.pt").write_bytes(b"other weights")
    assert cache.prepare(row) == [0, 1]


def test_an_extra_checkpoint_in_runs_turns_its_rows_on(setup, tmp_path):
    data, runs = setup
    shutil.copytree(runs / "nav-scene", tmp_path / "nav-scene-single")
    rows = {r.key: r for r in table_rows(tmp_path)["table1_navigation"]}
    assert rows["nav-scene-single"].not_run is None and rows["nav-scene-single-guided"].guided
    assert rows["nav-scene-one-stage"].not_run == f"no checkpoint {tmp_path / 'nav-scene-one-stage' / 'last.pt'}"
    ablations = {r.key: r for r in table_rows(tmp_path)["table4_ablations"]}
    assert ablations["nav-body"].not_run == f"no checkpoint {tmp_path / 'nav-body' / 'last.pt'}"
    assert "train-stage --stage nav-body --preset small" in train_command(tmp_path, data, "nav-body")


@pytest.mark.parametrize("run, check", [("nav-scene-single", lambda c: c.scene.branch == "single"),
                                        ("nav-scene-one-stage", lambda c: c.scene.one_stage),
                                        ("nav-base-no-known-relative", lambda c: not c.denoiser.known_relative),
                                        ("nav-body", lambda c: c.scene.branch == "controlnet"
                                         and c.denoiser.feature_dim == 268)])
def test_the_train_commands_of_the_extra_rows_configure_their_ablation(setup, run, check):
    data, runs = setup
    argv = shlex.split(train_command(runs, data, run))[3:]
    cfg = stage_config(build_parser().parse_args(argv))
    assert check(cfg) and cfg.stage == EXTRA_RUNS[run][0]


def test_mean_interval_is_the_student_t_interval():
    summary = mean_interval([1.0, 2.0, 3.0])
    assert summary["mean"] == 2.0
    assert summary["ci95"] == pytest.approx([2.0 - 4.302653 / 3 ** 0.5, 2.0 + 4.302653 / 3 ** 0.5], rel=1e-5)


def test_cli_refuses_missing_runs_and_a_small_limit(setup, tmp_path, capsys):
    data, runs = setup
    assert main(["eval", "--data", str(data), "--runs", str(tmp_path / "none"), "--reports", str(tmp_path / "r")]) == 2
    assert "nav-base/last.pt" in capsys.readouterr().err
    assert main(["eval", "--data", str(data), "--runs", str(runs), "--reports", str(tmp_path / "r"),
                 "--limit", "8"]) == 2
    assert "R-precision needs at least 32" in capsys.readouterr().err


def test_an_extra_rows_train_command_keeps_make_trains_global_batch(setup, tmp_path):
    data, runs = setup
    shutil.copytree(runs / "nav-scene", tmp_path / "nav-scene")
    (tmp_path / "stages.json").write_text(json.dumps({"settings": {"nav_scene": {"batch_size": 32}}}))
    command = train_command(tmp_path, data, "nav-scene-single")
    assert "--batch-size 32" in command
    assert stage_config(build_parser().parse_args(shlex.split(command)[3:])).train.batch_size == 32
