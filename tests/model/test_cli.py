import json

import pytest

from model.cli import main


def test_train_flags_override_the_preset(nav_data, tmp_path):
    out = tmp_path / "nav-scene"
    main(["train", "--stage", "nav-scene", "--scene-branch", "single", "--one-stage", "--data", str(nav_data),
          "--out", str(out), "--config", "small", "--steps", "1", "--batch-size", "2", "--lr", "0.001",
          "--text-encoder", "hash:64", "--save-every", "7", "--collision-weight", "2.5"])

    cfg = json.loads((out / "config.json").read_text())
    assert cfg["scene"]["branch"] == "single" and cfg["scene"]["one_stage"] is True
    assert cfg["train"]["lr"] == 0.001 and cfg["train"]["save_every"] == 7 and cfg["train"]["steps"] == 1
    assert cfg["train"]["collision_weight"] == 2.5
    assert cfg["text_encoder"] == "hash:64" and cfg["denoiser"]["text_dim"] == 64
    assert cfg["denoiser"]["latent_dim"] == 128


def test_unknown_stage_is_rejected():
    with pytest.raises(SystemExit):
        main(["train", "--stage", "nav-fly", "--data", "x", "--out", "y"])
