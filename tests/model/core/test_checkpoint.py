import pytest
import torch
from torch import nn

from model.core.checkpoint import checkpoint_config, load_checkpoint, save_checkpoint
from model.core.config import preset
from tests.helpers.crafted_files import crafted_checkpoint


def _payload() -> dict:
    """What `model.stages.train` writes: config dict, step, weights, EMA weights, optimiser state, statistics."""
    net = nn.Linear(3, 2)
    optimizer = torch.optim.AdamW(net.parameters())
    net(torch.ones(1, 3)).sum().backward()
    optimizer.step()
    return {"config": preset("paper", "nav-base").to_dict(), "step": 1, "model": net.state_dict(),
            "ema": net.state_dict(), "ema_count": 1, "optimizer": optimizer.state_dict(),
            "x0_mean": torch.zeros(5), "x0_std": torch.ones(5)}


def test_what_training_writes_loads_weights_only(tmp_path):
    save_checkpoint(tmp_path / "last.pt", _payload())
    loaded = load_checkpoint(tmp_path / "last.pt")
    assert loaded["step"] == 1 and loaded["optimizer"]["state"][0]["step"] == 1
    assert checkpoint_config(tmp_path / "last.pt", ("nav-base",)).stage == "nav-base"
    assert not list(tmp_path.glob("*.tmp"))
    save_checkpoint(tmp_path / "evaluator.pt", {"kind": "evaluator", **_payload()})
    assert load_checkpoint(tmp_path / "evaluator.pt", "evaluator")["kind"] == "evaluator"


def test_foreign_missing_or_malformed_files_are_named_in_one_line(tmp_path):
    torch.save({"weights": 1}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="other.pt"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        load_checkpoint(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    save_checkpoint(tmp_path / "bare.pt", {"step": 3})
    save_checkpoint(tmp_path / "bad-config.pt", {**_payload(), "config": {"wings": 2}})
    save_checkpoint(tmp_path / "evaluator.pt", {"kind": "evaluator", **_payload()})
    for name, message in (("junk.pt", "not a model checkpoint"), ("bare.pt", "config, model, ema, x0_mean, x0_std"),
                          ("bad-config.pt", "not a run config"), ("evaluator.pt", "not a model checkpoint")):
        with pytest.raises(ValueError, match=message) as error:
            checkpoint_config(tmp_path / name)
        assert str(error.value).startswith(str(tmp_path / name)) and "\n" not in str(error.value)


def test_a_checkpoint_that_would_run_code_is_refused_and_runs_none(tmp_path):
    marker = tmp_path / "ran"
    path = crafted_checkpoint(tmp_path / "evil.pt", marker)
    with pytest.raises(ValueError, match="refused: it asks for posix.system") as error:
        load_checkpoint(path)
    assert str(error.value).startswith(str(path)) and "\n" not in str(error.value)
    assert "retrained" in str(error.value)  # the hint for checkpoints of older versions
    assert not marker.exists()
    with open(path, "rb") as handle:  # the file is a real threat: torch's full unpickler runs it
        torch.load(handle, weights_only=False)
    assert marker.exists()
