import json

import pytest
import torch

from contract.errors import DatasetError
from model.core.config import RunConfig
from model.synthetic import SyntheticConfig, write_synthetic_dataset, write_synthetic_interactions
from pipelines.checks import UsageError
from pipelines.cli.main import main
from pipelines.train import (
    LEDGER,
    NAV,
    STAGES,
    StageSettings,
    TrainPipelineConfig,
    _train_stage,
    run_train_pipeline,
    samples_path,
)


def _tiny(steps: int = 2, body: bool = False) -> TrainPipelineConfig:
    return TrainPipelineConfig(nav_base=StageSettings(steps, batch_size=4), nav_scene=StageSettings(steps, batch_size=4),
                               body_base=StageSettings(steps, batch_size=4), body_object=StageSettings(steps, batch_size=4),
                               body=body, sample_steps=2, workers=1, threads=1, text_encoder="hash")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = write_synthetic_dataset(tmp_path_factory.mktemp("data") / "loco3dfront").parent
    write_synthetic_interactions(root / "sampaug", SyntheticConfig(pairs_per_split=(6, 2, 2)))
    return root


@pytest.fixture(autouse=True)
def _restore_threads():
    previous = torch.get_num_threads()
    yield
    torch.set_num_threads(previous)


def test_pipeline_trains_samples_and_scores_both_stages(data, tmp_path):
    runs = tmp_path / "runs"
    metrics = run_train_pipeline(data, runs, _tiny())
    assert json.loads((runs / "metrics.json").read_text()) == metrics
    for stage in NAV:
        config = json.loads((runs / stage / "config.json").read_text())
        assert config["stage"] == stage and config["train"]["steps"] == 2
        assert (runs / stage / "last.pt").is_file() and samples_path(runs, stage, "test").is_file()
        assert metrics[stage]["pairs"] == 6 and 0.0 <= metrics[stage]["collision_ratio"] <= 1.0
        assert metrics[stage]["position_error_m"] > 0.0  # measured on the prediction, not the imposed goal
        assert metrics["wall_seconds"][f"train {stage}"] > 0
    assert metrics["settings"]["nav-scene"]["scene"]["branch"] == "controlnet"
    assert metrics["ground_truth"]["position_error_m"] == 0.0
    assert set(metrics["wall_seconds"]) == {"train nav-base", "train nav-scene", "sample", "metrics", "total"}


def test_rerun_skips_finished_stages_and_redoes_a_missing_one(data, tmp_path):
    runs = tmp_path / "runs"
    first = run_train_pipeline(data, runs, _tiny())
    base_mtime = (runs / "nav-base" / "last.pt").stat().st_mtime_ns
    ledger = json.loads((runs / LEDGER).read_text())
    del ledger["seconds"]["sample"]
    (runs / LEDGER).write_text(json.dumps(ledger))
    samples_path(runs, "nav-scene", "test").unlink()
    second = run_train_pipeline(data, runs, _tiny())
    assert (runs / "nav-base" / "last.pt").stat().st_mtime_ns == base_mtime
    assert second["wall_seconds"]["train nav-base"] == first["wall_seconds"]["train nav-base"]
    assert samples_path(runs, "nav-scene", "test").is_file()
    assert second["nav-scene"] == first["nav-scene"]  # seeded sampling gives the same trajectories


def test_other_settings_are_refused(data, tmp_path):
    runs = tmp_path / "runs"
    run_train_pipeline(data, runs, _tiny())
    with pytest.raises(UsageError, match="stages.json.*other settings.*nav_base"):
        run_train_pipeline(data, runs, _tiny(steps=3))


def test_cli_subcommand(data, tmp_path, monkeypatch, capsys):
    seen = {}
    monkeypatch.setattr("pipelines.train.run_train_pipeline",
                        lambda d, r, cfg: seen.update(data=d, runs=r, cfg=cfg) or {"ok": 1})
    assert main(["train", "--data", str(data), "--runs", str(tmp_path), "--nav-scene-steps", "7",
                 "--nav-scene-lr", "0.001", "--workers", "3"]) == 0
    assert seen["cfg"].nav_scene == StageSettings(7, 0.001, TrainPipelineConfig().nav_scene.batch_size)
    assert seen["cfg"].nav_base == TrainPipelineConfig().nav_base and seen["cfg"].workers == 3
    assert seen["runs"] == tmp_path and seen["data"] == data
    assert json.loads(capsys.readouterr().out) == {"ok": 1}


def test_stage_config_splits_the_batch_among_workers():
    cfg = TrainPipelineConfig(nav_scene=StageSettings(5, 1e-3, 32), workers=2, seed=4)
    scene = cfg.stage_config("nav-scene")
    assert scene.train.batch_size == 16 and scene.train.steps == 5 and scene.train.lr == 1e-3
    assert scene.stage == "nav-scene" and scene.scene.branch == "controlnet" and scene.train.seed == 4
    assert cfg.stage_config("nav-base").scene.branch == "none"
    with pytest.raises(ValueError, match="does not split"):
        TrainPipelineConfig(nav_base=StageSettings(batch_size=33)).stage_config("nav-base")


def test_torchrun_stages_read_the_resolved_config_file(data, tmp_path, monkeypatch):
    launched = []
    monkeypatch.setattr("pipelines.train.subprocess.run", lambda command, **kw: launched.append(command))
    cfg = TrainPipelineConfig(nav_scene=StageSettings(5, batch_size=8), workers=2, text_encoder="hash")
    _train_stage(cfg, "nav-scene", data, tmp_path)
    command = launched[0]
    assert command[command.index("--nproc-per-node") + 1] == "2"
    config_file = command[command.index("--config-file") + 1]
    assert RunConfig.read_json(config_file) == cfg.stage_config("nav-scene")
    assert command[command.index("--base") + 1] == str(tmp_path / "nav-base" / "last.pt") and "--resume" not in command
    (tmp_path / "nav-scene" / "last.pt").touch()
    _train_stage(cfg, "nav-scene", data, tmp_path)
    assert "--resume" in launched[1]


def test_two_workers_train_through_torchrun_with_the_config_file(data, tmp_path):
    runs = tmp_path / "runs"
    cfg = TrainPipelineConfig(nav_base=StageSettings(2, batch_size=4), nav_scene=StageSettings(2, batch_size=4),
                              body=False, sample_steps=2, workers=2, threads=1, text_encoder="hash")
    metrics = run_train_pipeline(data, runs, cfg)
    for stage in NAV:
        launched = RunConfig.read_json(runs / stage / "launch_config.json")
        assert launched == cfg.stage_config(stage) and launched.train.batch_size == 2
        assert json.loads((runs / stage / "config.json").read_text())["train"]["steps"] == 2
        assert metrics[stage]["pairs"] == 6


def test_the_full_body_stages_train_sample_and_score(data, tmp_path):
    runs = tmp_path / "runs"
    metrics = run_train_pipeline(data, runs, _tiny(body=True))
    for stage in STAGES:
        assert (runs / stage / "last.pt").is_file() and json.loads((runs / stage / "config.json").read_text())["stage"] == stage
    assert metrics["lift"]["samples"] == 6 and metrics["lift"]["max_pelvis_distance_m"] < 1e-4
    assert 0.0 <= metrics["lift"]["ground_truth_foot_skating_ratio"] <= 1.0
    interaction = metrics["interaction"]
    assert interaction["ground_truth"]["samples"] == interaction["body-object"]["samples"] == 2
    assert interaction["ground_truth"]["position_error_m"] < 0.05  # walking at constant speed arrives
    assert {"train body-base", "train body-object", "sample"} <= set(metrics["wall_seconds"])
    assert (runs / "lift" / "test_metrics.csv").is_file() and (runs / "body-object" / "test_metrics.csv").is_file()


def test_an_empty_interaction_split_is_refused_before_any_training(data, tmp_path):
    empty = tmp_path / "data"
    write_synthetic_dataset(empty / "loco3dfront")
    write_synthetic_interactions(empty / "sampaug", SyntheticConfig(pairs_per_split=(6, 2, 0)))
    with pytest.raises(DatasetError, match="the 'test' split has no interactions .*--no-body"):
        run_train_pipeline(empty, tmp_path / "runs", _tiny(body=True))
    assert not (tmp_path / "runs").exists()
