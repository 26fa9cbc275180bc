import json

import pytest

from model.core.config import RunConfig, preset


def test_json_round_trip(tmp_path):
    cfg = preset("small")
    cfg.scene.branch = "single"
    cfg.write_json(tmp_path / "config.json")
    again = RunConfig.from_dict(json.loads((tmp_path / "config.json").read_text()))
    assert again == cfg and again.scene.branch == "single"


def test_unknown_keys_and_presets_fail_loudly():
    data = preset("paper").to_dict()
    data["denoiser"]["latnt_dim"] = 3
    with pytest.raises(ValueError, match="latnt_dim"):
        RunConfig.from_dict(data)
    with pytest.raises(ValueError, match="preset"):
        preset("huge")


def test_paper_sizes():
    d = preset("paper").denoiser
    assert (d.latent_dim, d.num_layers, d.num_heads, d.ff_dim, d.dropout) == (512, 8, 4, 1024, 0.1)
    assert preset("paper").diffusion.num_steps == 1000


def test_presets_are_per_stage():
    assert preset("small", "nav-scene").denoiser.frames_per_token == 8
    body = preset("small", "body-object")
    assert (body.stage, body.denoiser.frames_per_token, body.denoiser.feature_dim) == ("body-object", 2, 268)
    assert (body.train.known_weight, preset("small", "body-base").train.known_weight) == (200.0, 20.0)
    assert preset("paper", "body-base").denoiser.frames_per_token == 1
    with pytest.raises(ValueError, match="stage"):
        preset("small", "nav-walk")
