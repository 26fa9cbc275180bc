import csv

import numpy as np
import torch

from model.body.object_branch import body_bps
from model.core.checkpoint import load_checkpoint
from model.core.config import with_stage
from model.core.diffusion import TEXT_DROPPED, classifier_free
from model.stages.registry import build_model
from model.stages.train import train
from model.stages.trained import model_from_checkpoint


def test_body_bps_is_the_distance_to_the_nearest_joint_per_frame():
    basis = torch.randn(7, 3)
    center = torch.randn(2, 3)
    joints = torch.randn(2, 4, 22, 3, dtype=torch.float64)
    got = body_bps(basis, center, joints)
    points = (basis[None] + center[:, None]).double().numpy()
    brute = np.linalg.norm(points[:, None, :, None] - joints.numpy()[:, :, None], axis=-1).min(-1)
    np.testing.assert_allclose(got.numpy(), brute, atol=1e-6)


def _tiny_object_config(make_config, basis_points=16):
    cfg = with_stage(make_config("nav-base"), "body-object")
    cfg.object.basis_points, cfg.object.hidden_dim = basis_points, 16
    return cfg


def test_the_branch_starts_as_the_base_and_sees_the_noisy_body(make_config):
    cfg = _tiny_object_config(make_config)
    mean, std = torch.zeros(268), torch.ones(268)
    model = build_model(cfg, mean, std, basis=torch.randn(16, 3)).eval()
    xt = torch.randn(2, 6, 268, requires_grad=True)
    cond = {"text": torch.randn(2, cfg.denoiser.text_dim), "known": torch.zeros(2, 6, 268),
            "known_mask": torch.zeros(2, 6, 268), "valid": torch.ones(2, 6, dtype=torch.bool),
            "bps_object": torch.rand(2, 16), "bps_center": torch.zeros(2, 3)}
    t = torch.tensor([10, 500])
    torch.testing.assert_close(model(xt, t, cond), model.base(xt, t, cond))  # zero-initialised outputs
    signal = model.frame_signal(xt, cond)
    moved = model.frame_signal(xt + 0.5, cond)
    assert not torch.allclose(signal[..., :16], moved[..., :16]) and torch.equal(signal[..., 16:], moved[..., 16:])
    signal[..., :16].sum().backward()
    assert xt.grad is not None and xt.grad.abs().sum() > 0


def test_a_classifier_free_pair_computes_b_n_once_and_gives_the_same_output(make_config, monkeypatch):
    cfg = _tiny_object_config(make_config)
    model = build_model(cfg, torch.zeros(268), torch.ones(268), basis=torch.randn(16, 3)).eval()
    for zero in model.control.zero_linears:  # a trained branch: its signal reaches the output
        torch.nn.init.normal_(zero.weight, std=0.1)
    xt = torch.randn(2, 6, 268)
    cond = {"text": torch.randn(2, cfg.denoiser.text_dim), "known": torch.zeros(2, 6, 268),
            "known_mask": torch.zeros(2, 6, 268), "valid": torch.ones(2, 6, dtype=torch.bool),
            "bps_object": torch.rand(2, 16), "bps_center": torch.randn(2, 3)}
    t = torch.tensor([10, 500])
    batches = []
    frame_signal = model.frame_signal
    monkeypatch.setattr(model, "frame_signal", lambda x, c: batches.append(len(x)) or frame_signal(x, c))
    with torch.no_grad():
        paired = classifier_free(model, 2.5)(xt, t, cond)
        doubled = {k: torch.cat([v, v]) for k, v in cond.items()}
        doubled[TEXT_DROPPED] = torch.tensor([False, False, True, True])
        both = model(torch.cat([xt, xt]), torch.cat([t, t]), doubled)
    assert batches == [2, 4]  # B^n of 2 samples for the pair, of all 4 without the flag
    torch.testing.assert_close(paired, both[2:] + 2.5 * (both[:2] - both[2:]))


def test_body_object_fine_tunes_the_frozen_base(body_root, tmp_path, make_config):
    base_cfg = with_stage(make_config("nav-base"), "body-base")
    base_cfg.train.steps = 1
    base = train(base_cfg, body_root, tmp_path / "body-base")
    cfg = _tiny_object_config(make_config)
    cfg.train.steps = 2
    last = train(cfg, body_root, tmp_path / "body-object")  # finds the base at RUN/../body-base
    saved, base_saved = load_checkpoint(last), load_checkpoint(base)
    for name, value in base_saved["ema"].items():
        assert torch.equal(saved["model"][f"base.{name}"], value), name
    torch.testing.assert_close(saved["x0_mean"], base_saved["x0_mean"])  # the base's normalisation
    assert saved["model"]["control.zero_linears.0.weight"].abs().sum() > 0
    trained = model_from_checkpoint(last)
    assert trained.model.basis.abs().sum() > 0 and trained.model.basis.shape == (16, 3)


def test_body_object_penetration_penalty_is_logged_and_trained(body_root, tmp_path, make_config):
    base_cfg = with_stage(make_config("nav-base"), "body-base")
    base_cfg.train.steps = 1
    train(base_cfg, body_root, tmp_path / "body-base")
    cfg = _tiny_object_config(make_config)
    cfg.train.steps, cfg.train.penetration_weight, cfg.train.penetration_grid = 2, 10.0, 12
    train(cfg, body_root, tmp_path / "body-object")
    rows = list(csv.DictReader((tmp_path / "body-object" / "loss.csv").open()))
    assert "penetration" in rows[0] and all(float(r["penetration"]) >= 0 for r in rows)
    assert float(rows[-1]["total"]) >= float(rows[-1]["mse"])
