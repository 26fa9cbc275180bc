import csv
import json
import os
import socket

import pytest
import torch
import torch.multiprocessing as mp

from model.core.checkpoint import load_checkpoint
from model.core.config import RunConfig, TrainConfig
from model.core.optim import learning_rate
from model.stages.train import Trainer, train
from model.stages.trained import model_from_checkpoint


def _losses(run) -> list[tuple[int, str]]:
    with (run / "loss.csv").open() as f:
        return [(int(r["step"]), r["total"]) for r in csv.DictReader(f)]


def _loss_table(run) -> tuple[list[str], list[dict]]:
    with (run / "loss.csv").open() as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)


def test_nav_base_writes_curve_checkpoints_and_config(nav_data, tmp_path, make_config):
    cfg = make_config("nav-base")
    cfg.train.steps = 4
    last = train(cfg, nav_data.parent, tmp_path / "nav-base")
    run = tmp_path / "nav-base"
    assert last == run / "last.pt" and (run / "step-000003.pt").is_file()
    assert [s for s, _ in _losses(run)] == [1, 2, 3, 4]
    assert _loss_table(run)[0] == ["step", "total", "mse", "x0_mse", "known_mse", "samples_per_s"]
    saved = load_checkpoint(last)
    assert saved["step"] == 4 and RunConfig.from_dict(saved["config"]) == cfg
    assert RunConfig.from_dict(json.loads((run / "config.json").read_text())) == cfg
    trained = model_from_checkpoint(last)
    assert trained.step == 4 and not trained.model.training
    with pytest.raises(FileExistsError, match="--resume"):
        Trainer(cfg, nav_data.parent, run)


def test_resume_continues_exactly_like_an_uninterrupted_run(nav_data, tmp_path, make_config):
    cfg = make_config("nav-base")
    cfg.train.steps = 6
    train(cfg, nav_data.parent, tmp_path / "full")
    cfg.train.steps = 3
    train(cfg, nav_data.parent, tmp_path / "split")
    train(cfg, nav_data.parent, tmp_path / "split", resume=True, steps=6)
    assert _losses(tmp_path / "split") == _losses(tmp_path / "full")
    full, split = load_checkpoint(tmp_path / "full" / "last.pt"), load_checkpoint(tmp_path / "split" / "last.pt")
    for key in ("model", "ema"):
        for name, value in full[key].items():
            assert torch.equal(value, split[key][name]), (key, name)


def test_nav_scene_keeps_base_bit_identical_and_trains_branch(nav_data, tmp_path, make_config):
    base_cfg = make_config("nav-base")
    base_cfg.train.steps = 2
    train(base_cfg, nav_data.parent, tmp_path / "nav-base")
    base = load_checkpoint(tmp_path / "nav-base" / "last.pt")["ema"]
    cfg = make_config("nav-scene", "controlnet")
    cfg.train.steps = 3
    cfg.denoiser.dropout = 0.3  # ignored: the base checkpoint's denoiser config wins
    train(cfg, nav_data.parent, tmp_path / "nav-scene")  # finds the base at RUN/../nav-base/last.pt
    saved = load_checkpoint(tmp_path / "nav-scene" / "last.pt")
    assert RunConfig.from_dict(saved["config"]).denoiser == base_cfg.denoiser
    for key in ("model", "ema"):
        for name, value in base.items():
            assert torch.equal(saved[key][f"base.{name}"], value), (key, name)
    branch = "control.branch_layers.0.linear1.weight"
    assert not torch.equal(saved["model"][branch], base["layers.0.linear1.weight"])
    assert saved["model"]["control.zero_linears.0.weight"].abs().sum() > 0


def test_collision_weight_adds_the_floor_term_to_scene_stages_only(nav_data, tmp_path, make_config):
    base = make_config("nav-base")
    base.train.collision_weight = 5.0  # nav-base reads no floor map: ignored
    assert not Trainer(base, nav_data.parent, tmp_path / "base").data.dataset.floor_distance
    losses = {}
    for weight in (0.0, 1000.0):
        cfg = make_config("nav-scene", "single")
        cfg.train.steps, cfg.train.collision_weight = 1, weight
        trainer = Trainer(cfg, nav_data.parent, tmp_path / f"scene-{weight}")
        assert trainer.data.dataset.floor_distance == (weight > 0)
        trainer.run()
        losses[weight] = float(_losses(tmp_path / f"scene-{weight}")[0][1])
    # An untrained network's pelvis strays off the floor, and the same step otherwise gives the same MSE.
    assert losses[1000.0] > losses[0.0] + 1e-3


def test_loss_csv_logs_every_term_averaged_over_the_window(nav_data, tmp_path, make_config):
    tables = {}
    for log_every in (1, 2):
        cfg = make_config("nav-scene", "single")
        cfg.train.steps, cfg.train.log_every = 4, log_every
        cfg.train.known_weight, cfg.train.velocity_weight, cfg.train.collision_weight = 3.0, 0.5, 10.0
        train(cfg, nav_data.parent, tmp_path / f"every-{log_every}")
        tables[log_every] = _loss_table(tmp_path / f"every-{log_every}")
    header, rows = tables[1]
    assert header == ["step", "total", "mse", "x0_mse", "known_mse", "velocity", "collision", "samples_per_s"]
    terms = header[1:-1]
    for row in rows:
        value = {name: float(row[name]) for name in terms}
        assert value["total"] == pytest.approx(value["mse"] + 0.5 * value["velocity"] + 10.0 * value["collision"],
                                               abs=2e-5)
        assert value["known_mse"] > 0 and value["x0_mse"] > 0 and value["collision"] >= 0
    # The same run logged every 2 steps: each row is the mean of the two single-step rows.
    header, pairs = tables[2]
    assert header == tables[1][0] and [int(r["step"]) for r in pairs] == [2, 4]
    for i, row in enumerate(pairs):
        for name in terms:
            mean = (float(rows[2 * i][name]) + float(rows[2 * i + 1][name])) / 2
            assert float(row[name]) == pytest.approx(mean, abs=2e-6), (row["step"], name)


def test_resume_rewrites_an_old_loss_csv_and_refuses_a_foreign_one(nav_data, tmp_path, make_config):
    cfg = make_config("nav-base")
    cfg.train.steps = 2
    run = tmp_path / "run"
    train(cfg, nav_data.parent, run)
    (run / "loss.csv").write_text("step,loss,samples_per_s\n1,1.500000,10.0\n2,1.250000,11.0\n3,9.0,12.0\n")
    train(cfg, nav_data.parent, run, resume=True, steps=3)
    header, rows = _loss_table(run)
    assert header == ["step", "total", "mse", "x0_mse", "known_mse", "samples_per_s"]
    assert [(r["step"], r["total"], r["mse"], r["samples_per_s"]) for r in rows[:2]] == [
        ("1", "1.500000", "", "10.0"), ("2", "1.250000", "", "11.0")]
    assert len(rows) == 3 and rows[2]["step"] == "3" and all(rows[2][name] for name in header)
    (run / "loss.csv").write_text("step,loss,lr\n1,1.5,0.1\n")
    with pytest.raises(ValueError, match="move the file away"):
        Trainer(cfg, nav_data.parent, run, resume=True, steps=4)


def test_nav_scene_without_base_names_the_missing_file(nav_data, tmp_path, make_config):
    with pytest.raises(FileNotFoundError, match="nav-base"):
        Trainer(make_config("nav-scene", "controlnet"), nav_data.parent, tmp_path / "nav-scene")


@pytest.mark.parametrize("branch", ["single", "controlnet-one-stage"])
def test_scene_variants_train_from_scratch(nav_data, tmp_path, make_config, branch):
    cfg = make_config("nav-scene", branch.split("-")[0])
    cfg.scene.one_stage = branch.endswith("one-stage")
    cfg.train.steps = 2
    train(cfg, nav_data.parent, tmp_path / branch)
    assert len(_losses(tmp_path / branch)) == 2


def _ddp_worker(rank: int, world: int, port: int, data, out, cfg_dict) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), RANK=str(rank),
                      WORLD_SIZE=str(world), LOCAL_RANK=str(rank))
    torch.set_num_threads(1)
    trainer = Trainer(RunConfig.from_dict(cfg_dict), data, out)
    trainer.run()
    # Parameters only: batch-norm statistics are per rank (DDP re-broadcasts rank 0's each forward).
    torch.save(dict(trainer.model.named_parameters()), out.parent / f"rank{rank}.pt")
    torch.distributed.destroy_process_group()


def test_two_process_ddp_with_gloo(nav_data, tmp_path, make_config):
    # The ControlNet stage: DDP must cope with the frozen base and the map encoder's batch norm.
    base_cfg = make_config("nav-base")
    base_cfg.train.steps = 1
    train(base_cfg, nav_data.parent, tmp_path / "nav-base")
    cfg = make_config("nav-scene", "controlnet")
    cfg.train.steps = 2
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    mp.spawn(_ddp_worker, args=(2, port, nav_data.parent, tmp_path / "nav-scene", cfg.to_dict()), nprocs=2)
    assert [s for s, _ in _losses(tmp_path / "nav-scene")] == [1, 2]
    rank0, rank1 = torch.load(tmp_path / "rank0.pt"), torch.load(tmp_path / "rank1.pt")
    for name, value in rank0.items():
        assert torch.equal(value, rank1[name]), name
    assert not torch.equal(rank0["control.zero_linears.0.weight"], torch.zeros_like(rank0["control.zero_linears.0.weight"]))


def test_ema_warms_up_and_keeps_unchanged_weights_exact():
    from model.core.optim import ema_update

    avg = ema_update(0.999)
    early = avg(torch.zeros(3), torch.ones(3), torch.tensor(0))
    torch.testing.assert_close(early, torch.full((3,), 0.9))  # decay (1 + 0) / (10 + 0)
    late = avg(torch.zeros(3), torch.ones(3), torch.tensor(10**6))
    torch.testing.assert_close(late, torch.full((3,), 0.001))
    x = torch.randn(1000)
    assert torch.equal(avg(x.clone(), x, torch.tensor(5)), x)


def test_cosine_schedule_warms_up_then_anneals_to_zero():
    tc = TrainConfig(steps=110, lr=1e-3, lr_schedule="cosine", warmup_steps=10)
    assert learning_rate(tc, 0) == pytest.approx(1e-4) and learning_rate(tc, 9) == pytest.approx(1e-3)
    assert learning_rate(tc, 60) == pytest.approx(5e-4) and learning_rate(tc, 110) == 0.0
    assert learning_rate(TrainConfig(lr=3e-4), 50) == 3e-4
    with pytest.raises(ValueError, match="lr_schedule"):
        learning_rate(TrainConfig(lr_schedule="linear"), 0)


def test_training_shows_step_loss_rate_and_time_left(nav_data, tmp_path, make_config, capsys):
    cfg = make_config("nav-base")
    cfg.train.steps = 3
    train(cfg, nav_data.parent, tmp_path / "shown")
    shown = capsys.readouterr().err.replace("\r", "\n").splitlines()
    last = [line for line in shown if line.startswith("nav-base:")][-1]
    assert "3/3" in last and "samples/s" in last and "loss" in last and "<00:00" in last
    Trainer(cfg, nav_data.parent, tmp_path / "quiet").run(progress=False)
    assert "nav-base:" not in capsys.readouterr().err


def test_body_base_trains_on_both_datasets_and_resumes_exactly(body_root, tmp_path, make_config):
    from model.core.config import with_stage

    cfg = with_stage(make_config("nav-base"), "body-base")
    cfg.train.steps = 4
    train(cfg, body_root, tmp_path / "full")
    cfg.train.steps = 2
    train(cfg, body_root, tmp_path / "split")
    train(cfg, body_root, tmp_path / "split", resume=True, steps=4)
    assert _losses(tmp_path / "full") == _losses(tmp_path / "split")
    trained = model_from_checkpoint(tmp_path / "full" / "last.pt")
    assert trained.config.stage == "body-base" and trained.mean.shape == (268,)
    with pytest.raises(ValueError, match="models 268-d frames"):
        bad = make_config("nav-base")
        bad.stage = "body-base"
        Trainer(bad, body_root, tmp_path / "bad")
