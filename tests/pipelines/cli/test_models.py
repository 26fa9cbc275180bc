"""`python -m pipelines` model commands: train-stage overrides and the one-line user errors of
train, train-stage, sample, evaluate and bench."""

import json

import pytest

from tests.pipelines.cli_helpers import assert_user_error, run

TINY = ["--preset", "small", "--steps", "1", "--batch-size", "2", "--text-encoder", "hash:64", "--log-every", "1"]


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    from model.synthetic import SyntheticConfig, write_synthetic_dataset

    root = tmp_path_factory.mktemp("data")
    write_synthetic_dataset(root / "loco3dfront", SyntheticConfig(pairs_per_split=(8, 2, 2), shards_per_split=1))
    return root


@pytest.fixture(scope="module")
def base_checkpoint(data, tmp_path_factory):
    from pipelines.cli.main import main

    out = tmp_path_factory.mktemp("runs") / "nav-base"
    assert main(["train-stage", "--stage", "nav-base", "--data", str(data), "--out", str(out), *TINY]) == 0
    return out / "last.pt"


def test_train_stage_flags_override_the_preset(data, tmp_path, capsys):
    out = tmp_path / "nav-scene"
    status, _, err = run(capsys, "train-stage", "--stage", "nav-scene", "--scene-branch", "single", "--one-stage",
                         "--data", data, "--out", out, "--preset", "small", "--steps", 1, "--batch-size", 2, "--lr",
                         0.001, "--text-encoder", "hash:64", "--save-every", 7, "--collision-weight", 2.5)
    assert status == 0, err
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["scene"]["branch"] == "single" and cfg["scene"]["one_stage"] is True
    assert cfg["train"]["lr"] == 0.001 and cfg["train"]["save_every"] == 7 and cfg["train"]["steps"] == 1
    assert cfg["train"]["collision_weight"] == 2.5
    assert cfg["text_encoder"] == "hash:64" and cfg["denoiser"]["text_dim"] == 64
    assert cfg["denoiser"]["latent_dim"] == 128


def test_train_stage_from_a_config_file_equals_the_flags(data, base_checkpoint, tmp_path, capsys):
    from model.core.config import RunConfig

    written = RunConfig.from_dict(json.loads((base_checkpoint.parent / "config.json").read_text()))
    written.write_json(tmp_path / "run.json")
    out = tmp_path / "again"
    assert run(capsys, "train-stage", "--config-file", tmp_path / "run.json", "--data", data, "--out", out)[0] == 0
    assert json.loads((out / "config.json").read_text()) == json.loads((base_checkpoint.parent / "config.json").read_text())
    assert_user_error(capsys, ["train-stage", "--config-file", tmp_path / "run.json", "--preset", "small", "--data", data,
                               "--out", tmp_path / "x"], "--config-file and --preset")
    (tmp_path / "bad.json").write_text('{"stage": "nav-base", "wings": 2}')
    assert_user_error(capsys, ["train-stage", "--config-file", tmp_path / "bad.json", "--data", data, "--out",
                               tmp_path / "y"], "--config-file", "bad.json: not a run config", "wings")


def test_train_stage_user_errors(data, base_checkpoint, tmp_path, capsys):
    runs = base_checkpoint.parent.parent
    assert_user_error(capsys, ["train-stage", "--stage", "nav-base", "--data", tmp_path, "--out", tmp_path / "o", *TINY],
                      "loco3dfront: no manifest.json; run `make datasets`")
    assert_user_error(capsys, ["train-stage", "--stage", "nav-base", "--data", data / "loco3dfront", "--out",
                               tmp_path / "o", *TINY], "is a dataset folder: pass the folder that holds it")
    assert_user_error(capsys, ["train-stage", "--stage", "nav-base", "--data", data, "--out", runs / "nav-base", *TINY],
                      "--out", "holds last.pt; pass --resume")
    assert_user_error(capsys, ["train-stage", "--stage", "nav-scene", "--data", data, "--out", tmp_path / "scene", *TINY],
                      "--base", "nav-base/last.pt: no such file")
    scene = tmp_path / "scene"
    assert run(capsys, "train-stage", "--stage", "nav-scene", "--data", data, "--out", scene, "--base", base_checkpoint,
               *TINY)[0] == 0
    assert_user_error(capsys, ["train-stage", "--stage", "nav-scene", "--data", data, "--out", tmp_path / "scene2",
                               "--base", scene / "last.pt", *TINY],
                      "--base", "a nav-scene checkpoint, expected nav-base")
    assert_user_error(capsys, ["train-stage", "--stage", "nav-base", "--data", data, "--out", tmp_path / "z",
                               "--preset", "small", "--steps", 0], "--steps 0: must be > 0")
    assert_user_error(capsys, ["train-stage", "--stage", "nav-base", "--data", data, "--out", tmp_path / "z",
                               *TINY, "--penetration-weight", -1], "--penetration-weight -1.0: must be >= 0")


def test_sample_and_evaluate_user_errors(data, base_checkpoint, tmp_path, capsys):
    out = tmp_path / "s.parquet"
    assert_user_error(capsys, ["sample", "--checkpoint", "/nonexistent.pt", "--data", data, "--out", out],
                      "--checkpoint /nonexistent.pt: no such file")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    assert_user_error(capsys, ["sample", "--checkpoint", junk, "--data", data, "--out", out],
                      "--checkpoint", "junk.pt: not a model checkpoint")
    assert_user_error(capsys, ["sample", "--checkpoint", base_checkpoint, "--data", data, "--out", out,
                               "--split", "dev"], "--split dev", "has the splits test, train, val")
    assert_user_error(capsys, ["sample", "--checkpoint", base_checkpoint, "--data", data, "--out", tmp_path / "s.csv"],
                      "--out", "expected a .parquet file")
    assert_user_error(capsys, ["sample", "--checkpoint", base_checkpoint, "--data", data, "--out", out,
                               "--collision-weight", "-1"], "--collision-weight -1.0: must be >= 0")
    status, _, err = run(capsys, "sample", "--checkpoint", base_checkpoint, "--data", data, "--out", out,
                         "--limit", 2, "--sample-steps", 2)
    assert status == 0, err
    status, printed, err = run(capsys, "evaluate", "--data", data, "--samples", out)
    assert status == 0 and json.loads(printed)["pairs"] == 2, err
    assert_user_error(capsys, ["evaluate", "--data", data, "--split", "train", "--samples", out],
                      "--samples", "s.parquet", "is not a pair of split 'train'")
    assert_user_error(capsys, ["evaluate", "--data", data, "--samples", tmp_path / "none.parquet"],
                      "--samples", "none.parquet: no such file")


def test_train_and_bench_user_errors(data, tmp_path, capsys):
    assert_user_error(capsys, ["train", "--data", tmp_path, "--runs", tmp_path / "runs"],
                      "loco3dfront: no manifest.json")
    assert_user_error(capsys, ["train", "--data", data, "--runs", tmp_path / "runs", "--split", "dev"],
                      "--split dev")
    assert_user_error(capsys, ["train", "--data", data, "--runs", tmp_path / "runs", "--workers", 0],
                      "--workers 0: must be > 0")
    assert_user_error(capsys, ["train", "--data", data, "--runs", tmp_path / "runs", "--nav-scene-steps", 0],
                      "--nav-scene-steps 0: must be > 0")
    assert_user_error(capsys, ["bench", "--only", "nope"], "--only", "invalid choice: 'nope'")
    assert_user_error(capsys, ["train-stage", "--stage", "nav-fly", "--out", tmp_path], "--stage", "nav-fly")


def test_train_stage_body_base_needs_both_datasets(data, tmp_path, capsys):
    from model.synthetic import SyntheticConfig, write_synthetic_interactions

    argv = ["train-stage", "--stage", "body-base", "--out", tmp_path / "body", *TINY]
    assert_user_error(capsys, [*argv, "--data", data], "sampaug: no manifest.json")
    root = tmp_path / "both"
    root.mkdir()
    (root / "loco3dfront").symlink_to(data / "loco3dfront")
    write_synthetic_interactions(root / "sampaug", SyntheticConfig(pairs_per_split=(4, 1, 1)))
    status, _, err = run(capsys, *argv, "--data", root)
    assert status == 0, err
    cfg = json.loads((tmp_path / "body" / "config.json").read_text())
    assert cfg["stage"] == "body-base" and cfg["denoiser"]["feature_dim"] == 268
    assert_user_error(capsys, ["sample", "--checkpoint", tmp_path / "body" / "last.pt", "--data", data,
                               "--out", tmp_path / "s.parquet"], "a body-base checkpoint, expected nav-base or nav-scene")
    nav = base_checkpoint_of(data, tmp_path, capsys)
    samples = tmp_path / "nav.parquet"
    assert run(capsys, "sample", "--checkpoint", nav, "--data", data, "--out", samples, "--limit", 2,
               "--sample-steps", 2)[0] == 0
    lifted = tmp_path / "lift.parquet"
    status, _, err = run(capsys, "lift", "--checkpoint", tmp_path / "body" / "last.pt", "--trajectories", samples,
                         "--data", data, "--out", lifted, "--sample-steps", 2)
    assert status == 0 and lifted.is_file(), err
    guided = tmp_path / "guided.parquet"
    status, _, err = run(capsys, "lift", "--checkpoint", tmp_path / "body" / "last.pt", "--trajectories", samples,
                         "--data", data, "--out", guided, "--sample-steps", 2, "--inpainting", "guide",
                         "--trajectory-weight", 5, "--pelvis-out", tmp_path / "pelvis.parquet")
    assert status == 0 and guided.is_file(), err
    status, printed, err = run(capsys, "evaluate", "--data", data, "--samples", tmp_path / "pelvis.parquet")
    assert status == 0 and json.loads(printed)["pairs"] == 2, err
    assert_user_error(capsys, ["lift", "--checkpoint", tmp_path / "body" / "last.pt", "--trajectories", samples,
                               "--data", data, "--out", guided, "--inpainting", "guide", "--trajectory-weight", -1],
                      "--trajectory-weight -1.0: must be >= 0")
    assert_user_error(capsys, ["lift", "--checkpoint", nav, "--trajectories", samples, "--data", data, "--out", lifted],
                      "--checkpoint", "a nav-base checkpoint, expected body-base")
    # Table 4's full-body representation: the floor-map branch on the frozen body-base.
    nav_body = ["train-stage", "--stage", "nav-body", "--data", data, "--out", tmp_path / "nav-body", *TINY]
    assert_user_error(capsys, [*nav_body, "--base", nav], "--base", "a nav-base checkpoint, expected body-base")
    status, _, err = run(capsys, *nav_body, "--base", tmp_path / "body" / "last.pt")
    assert status == 0, err
    bodies, paths = tmp_path / "nav-body-bodies.parquet", tmp_path / "nav-body-paths.parquet"
    sample_body = ["sample", "--checkpoint", tmp_path / "nav-body" / "last.pt", "--data", data, "--out", paths,
                   "--limit", 2, "--sample-steps", 2]
    assert_user_error(capsys, sample_body, "--bodies-out", "generates bodies")
    assert_user_error(capsys, [*sample_body, "--bodies-out", bodies, "--goal-weight", 30], "no test-time guidance")
    assert_user_error(capsys, ["sample", "--checkpoint", nav, "--data", data, "--out", paths, "--bodies-out", bodies],
                      "--bodies-out", "root trajectories only")
    status, _, err = run(capsys, *sample_body, "--bodies-out", bodies)
    assert status == 0, err
    status, printed, err = run(capsys, "evaluate", "--data", data, "--samples", paths)
    assert status == 0 and json.loads(printed)["pairs"] == 2, err
    status, printed, err = run(capsys, "evaluate-body", "lift", "--samples", bodies)
    assert status == 0 and json.loads(printed)["max_pelvis_distance_m"] < 1e-4, err  # `root` is its own pelvis
    body_object = ["train-stage", "--stage", "body-object", "--data", root, "--out", tmp_path / "body-object", *TINY,
                   "--basis-points", 16]
    assert_user_error(capsys, [*body_object, "--base", nav], "--base", "a nav-base checkpoint, expected body-base")
    status, _, err = run(capsys, *body_object, "--base", tmp_path / "body" / "last.pt")
    assert status == 0, err
    interactions = tmp_path / "interactions.parquet"
    status, _, err = run(capsys, "interact", "--checkpoint", tmp_path / "body-object" / "last.pt", "--data", root,
                         "--split", "test", "--out", interactions, "--sample-steps", 2)
    assert status == 0, err
    status, printed, err = run(capsys, "evaluate-body", "interaction", "--samples", interactions, "--data", root,
                               "--per-sample", tmp_path / "i.csv")
    summary = json.loads(printed)
    assert status == 0 and summary["samples"] == 1 and 0.0 <= summary["penetration_ratio"] <= 1.0, err
    status, printed, _ = run(capsys, "evaluate-body", "lift", "--samples", lifted)
    assert status == 0 and json.loads(printed)["max_pelvis_distance_m"] < 1e-4
    assert_user_error(capsys, ["interact", "--checkpoint", nav, "--data", root, "--out", interactions],
                      "--checkpoint", "expected body-base or body-object")
    assert_user_error(capsys, ["evaluate-body", "interaction", "--samples", lifted, "--data", root], "no column")
    assert_user_error(capsys, ["lift", "--checkpoint", tmp_path / "body" / "last.pt", "--trajectories", lifted,
                               "--data", data, "--out", tmp_path / "again.parquet"], "lift.parquet", "no column")


def base_checkpoint_of(data, tmp_path, capsys):
    out = tmp_path / "nav-base"
    assert run(capsys, "train-stage", "--stage", "nav-base", "--data", data, "--out", out, *TINY)[0] == 0
    return out / "last.pt"


EVALUATOR_TINY = ["--steps", "2", "--batch-size", "8", "--latent-dim", "8", "--model-dim", "16", "--num-layers", "1",
                  "--num-heads", "2", "--ff-dim", "16", "--text-hidden", "16", "--retrieval-repeats", "1",
                  "--text-encoder", "hash:32"]


def test_evaluator_trains_into_runs_evaluator_and_a_rerun_reports_it(data, tmp_path, capsys):
    from model.synthetic import SyntheticConfig, write_synthetic_dataset, write_synthetic_interactions

    assert_user_error(capsys, ["evaluator", "--data", data, "--runs", tmp_path / "runs", *EVALUATOR_TINY],
                      "--data", "sampaug")
    root = tmp_path / "data"
    write_synthetic_dataset(root / "loco3dfront", SyntheticConfig(pairs_per_split=(8, 2, 32), shards_per_split=1))
    write_synthetic_interactions(root / "sampaug", SyntheticConfig(pairs_per_split=(4, 2, 2)))
    argv = ["evaluator", "--data", root, "--runs", tmp_path / "runs", *EVALUATOR_TINY]
    status, out, err = run(capsys, *argv)
    assert status == 0, err
    metrics = json.loads(out)
    assert metrics["test_motions"] == 34 and set(metrics["text_to_motion"]) >= {"R@1", "R@3"}
    assert json.loads((tmp_path / "runs" / "evaluator" / "metrics.json").read_text()) == metrics
    assert json.loads(run(capsys, *argv)[1]) == metrics
    assert_user_error(capsys, [*argv, "--lr", "0.5"], "--runs", "exists with other settings")
