"""Files from someone else that would run code when unpickled (`tests.helpers.crafted_files`) are refused
by every command that reads them, each with one line naming the file, before any work; none of
their code runs (the marker file never appears)."""

from __future__ import annotations

import json

import pytest
import torch

from contract.dataset import open_dataset
from model.core.checkpoint import save_checkpoint
from model.core.config import preset
from model.synthetic import SyntheticConfig, write_synthetic_dataset, write_synthetic_interactions
from pipelines.cli.eval import NEEDED
from sampaug.chairs import write_procedural_chairs
from tests.helpers.crafted_files import crafted_checkpoint, crafted_npy, crafted_smplx_model, crafted_take
from tests.pipelines.cli_helpers import assert_user_error, run
from tests.sampaug.smplx_files import write_smplx_model

REFUSED = "refused: it asks for posix.system"


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    write_synthetic_dataset(root / "loco3dfront", SyntheticConfig(pairs_per_split=(2, 1, 1), shards_per_split=1))
    write_synthetic_interactions(root / "sampaug", SyntheticConfig(pairs_per_split=(2, 1, 1)), basis_size=8)
    return root


def _stage_checkpoint(path, stage: str) -> None:
    """A checkpoint that passes the commands' checks (its weights are never loaded here)."""
    save_checkpoint(path, {"config": preset("small", stage).to_dict(), "step": 0, "model": {}, "ema": {},
                           "x0_mean": torch.zeros(1), "x0_std": torch.ones(1)})


def _refused(capsys, marker, argv: list, *fragments: str) -> None:
    """One error line holding `fragments`, exit 2, and the crafted file's code did not run."""
    assert_user_error(capsys, argv, *map(str, fragments))
    assert not marker.exists(), argv


def test_a_crafted_checkpoint_is_refused_by_every_command(data, house, tmp_path, capsys):
    marker = tmp_path / "ran"
    evil = crafted_checkpoint(tmp_path / "evil.pt", marker)
    out = tmp_path / "out.parquet"
    for argv in (["sample", "--checkpoint", evil, "--data", data, "--split", "test", "--out", out],
                 ["lift", "--checkpoint", evil, "--trajectories", tmp_path / "t.parquet", "--data", data, "--out", out],
                 ["interact", "--checkpoint", evil, "--data", data, "--out", out],
                 ["train-stage", "--stage", "nav-scene", "--data", data, "--out", tmp_path / "scene", "--base", evil]):
        _refused(capsys, marker, argv, evil, REFUSED, "retrained")
    runs = tmp_path / "runs"
    first = crafted_checkpoint(runs / "nav-base" / "last.pt", marker)
    _refused(capsys, marker, ["train-stage", "--stage", "nav-base", "--data", data, "--resume", "--out", first.parent],
             first, REFUSED)
    evaluate = ["eval", "--data", data, "--runs", runs, "--reports", tmp_path / "reports"]
    _refused(capsys, marker, evaluate, first, REFUSED)
    for stage in NEEDED:
        _stage_checkpoint(runs / stage / "last.pt", stage)
    _refused(capsys, marker, evaluate, crafted_checkpoint(runs / "evaluator" / "last.pt", marker), REFUSED)
    front, future, room = house
    _refused(capsys, marker, ["generate", "--runs", runs, "--front", front, "--future", future, "--room", room.room_id,
                              "--nav-text", "walk", "--interact-text", "sit", "--out", tmp_path / "gen", "--no-video"],
             crafted_checkpoint(runs / "nav-scene" / "last.pt", marker), REFUSED)
    assert not (tmp_path / "reports").exists() and not (tmp_path / "gen").exists()


def test_a_malformed_checkpoint_is_one_line(data, tmp_path, capsys):
    save_checkpoint(tmp_path / "bare.pt", {"step": 3})
    assert_user_error(capsys, ["sample", "--checkpoint", tmp_path / "bare.pt", "--data", data, "--out",
                               tmp_path / "o.parquet"], "bare.pt: not a model checkpoint", "config, model")


def test_view_refuses_a_pickled_motion(tmp_path, capsys):
    marker = tmp_path / "ran"
    motion = crafted_npy(tmp_path / "gen" / "motion.npy", marker)
    _refused(capsys, marker, ["view", tmp_path / "gen", "--out", tmp_path / "page.html"], motion,
             "Object arrays cannot be loaded when allow_pickle=False")
    assert not (tmp_path / "page.html").exists()


def test_build_sampaug_refuses_a_crafted_model_and_counts_a_crafted_take(tmp_path, capsys):
    marker = tmp_path / "ran"
    write_procedural_chairs(tmp_path / "F", count=2, seed=5)
    take = crafted_take(tmp_path / "SAMP" / "evil_stageII.pkl", marker)
    models = tmp_path / "models"
    model = crafted_smplx_model(models / "smplx" / "SMPLX_NEUTRAL.npz", marker)
    build = ["build", "sampaug", "--samp", tmp_path / "SAMP", "--future", tmp_path / "F", "--out", tmp_path / "out",
             "--smplx-model", models, "--workers", 1, "--no-progress", "--sdf-resolution", 16]
    _refused(capsys, marker, build, "--smplx-model", model, "refused: the pickle asks for posix.system")
    assert not (tmp_path / "out").exists()
    write_smplx_model(model)  # a model file that holds what real ones hold passes
    status, out, err = run(capsys, *build, "--allow-empty")
    assert status == 0, err
    assert json.loads(out)["rejects"] == {"unsafe_pickle": 1}
    rejects = [json.dumps(r) for r in open_dataset(tmp_path / "out", "sampaug").table("rejects").to_pylist()]
    assert len(rejects) == 1 and take.name in rejects[0] and "posix.system" in rejects[0]
    assert not marker.exists()
    status, _, err = run(capsys, *build)  # without --allow-empty the empty build is one error line
    errors = [line for line in err.splitlines() if line.startswith("error: ")]
    assert status == 2 and len(errors) == 1 and "unsafe_pickle: 1" in errors[0], err

