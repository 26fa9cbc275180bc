import pytest
import torch

from model.checkpoint import load_checkpoint, save_checkpoint


def test_round_trip_and_atomic_name(tmp_path):
    save_checkpoint(tmp_path / "last.pt", {"step": 3})
    assert load_checkpoint(tmp_path / "last.pt")["step"] == 3
    assert not list(tmp_path.glob("*.tmp"))


def test_foreign_or_missing_files_are_named(tmp_path):
    torch.save({"weights": 1}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="other.pt"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        load_checkpoint(tmp_path / "missing.pt")
