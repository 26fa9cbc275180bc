import csv
import json

import pandas as pd
import pytest

import pipelines.generation.batch as batch
from pipelines.generation.batch import row_seed
from pipelines.generation.run import generate, load_models
from tests.helpers.tiny_runs import unloadable_runs
from tests.pipelines.cli_helpers import assert_user_error, run

GENERATED = {"motion.npy", "features.npy", "motion.bvh", "topdown.png", "report.json", "config.json"}


def _rows(path, house, rows):
    """A rows CSV: `rows` are (id, nav_text, seed) cells over the house's room."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["id", "room", "nav_text", "seed"])
        writer.writerows([row_id, house[2].room_id, text, seed] for row_id, text, seed in rows)
    return path


def _args(runs, house, rows, out, *extra):
    path, future, _ = house
    return ["generate-batch", "--runs", runs, "--front", path, "--future", future, "--rows", rows, "--out", out,
            "--interact-text", "a person sits down", "--steps", "3", "--interaction-frames", "20", "--no-video",
            "--seed", "7", *extra]


def _two_rows(tmp_path, house):
    return _rows(tmp_path / "rows.csv", house, [("a", "a person walks to the chair", ""),
                                                 ("", "a person walks slowly to the chair", "5")])


def _summary(out):
    return pd.read_csv(out / "summary.csv", keep_default_na=False).set_index("id")


def _spy(monkeypatch, fail=()):
    """Wrap the batch's `generate` and `load_models`: count calls, fail the rows in `fail`."""
    calls = {"generate": [], "load": 0}

    def spy_generate(cfg, load):
        calls["generate"].append(cfg.out.name)
        if cfg.out.name in fail:
            raise RuntimeError(f"row {cfg.out.name} broke")
        return generate(cfg, load)

    def spy_load(checkpoints):
        calls["load"] += 1
        return load_models(checkpoints)

    monkeypatch.setattr(batch, "generate", spy_generate)
    monkeypatch.setattr(batch, "load_models", spy_load)
    batch._loaded.cache_clear()
    return calls


def test_two_rows_give_two_generate_folders_and_a_summary(runs, house, tmp_path, capsys, monkeypatch):
    calls = _spy(monkeypatch)
    out = tmp_path / "out"
    status, stdout, err = run(capsys, *_args(runs, house, _two_rows(tmp_path, house), out))
    assert status == 0, err
    assert json.loads(stdout)["done"] == 2
    assert calls == {"generate": ["2", "a"], "load": 1}  # models loaded once for both rows
    for row_id in ("a", "2"):
        assert GENERATED <= {p.name for p in (out / row_id).iterdir()}
    reports = {r: json.loads((out / r / "report.json").read_text()) for r in ("a", "2")}
    assert reports["a"]["seed"] == row_seed(7, "a") and reports["2"]["seed"] == 5
    assert reports["2"]["inputs"]["nav_text"] == "a person walks slowly to the chair"
    assert {r["inputs"]["steps"] for r in reports.values()} == {3}  # from the command line
    summary = _summary(out)
    assert list(summary.index) == ["a", "2"] and list(summary["row"]) == [1, 2]
    assert set(summary["status"]) == {"done"} and not summary["resumed"].any()
    for row_id, report in reports.items():
        assert summary.loc[row_id, "seconds.navigation"] == report["seconds"]["navigation"]
        assert summary.loc[row_id, "metrics.navigation.collision_ratio"] == \
            report["metrics"]["navigation"]["collision_ratio"]
    assert json.loads((out / "summary.json").read_text())[0]["metrics"] == reports["a"]["metrics"]
    config = json.loads((out / "config.json").read_text())
    assert set(config["rows"]) == {"a", "2"} and config["defaults"]["steps"] == 3


def test_a_rerun_resumes_retries_failures_and_redoes_incomplete_rows(runs, house, tmp_path, capsys, monkeypatch):
    rows, out = _two_rows(tmp_path, house), tmp_path / "out"
    _spy(monkeypatch, fail={"2"})
    status, stdout, _ = run(capsys, *_args(runs, house, rows, out))
    assert status == 1 and json.loads(stdout)["failed_rows"] == {"2": "RuntimeError: row 2 broke"}
    summary = _summary(out)
    assert summary.loc["2", "status"] == "failed" and "row 2 broke" in summary.loc["2", "reason"]
    assert summary.loc["a", "status"] == "done"

    calls = _spy(monkeypatch)
    assert run(capsys, *_args(runs, house, rows, out))[0] == 0
    assert calls["generate"] == ["2"]  # only the failed row
    assert list(_summary(out)["resumed"]) == [True, False]

    calls = _spy(monkeypatch, fail={"a", "2"})
    assert run(capsys, *_args(runs, house, rows, out))[0] == 0
    assert calls == {"generate": [], "load": 0}  # nothing to do
    assert list(_summary(out)["resumed"]) == [True, True]

    (out / "a" / "report.json").unlink()  # a row left half-written
    calls = _spy(monkeypatch)
    assert run(capsys, *_args(runs, house, rows, out))[0] == 0
    assert calls["generate"] == ["a"] and (out / "a" / "report.json").is_file()


def test_bad_rows_are_refused_with_their_numbers_before_a_model_loads(house, tmp_path, capsys):
    runs = unloadable_runs(tmp_path)  # loading any model would fail with another error
    rows = _rows(tmp_path / "rows.csv", house, [("a", "a person walks", ""), ("b", " ", ""), ("a", "walks", ""),
                                                ("c", "walks", "x")])
    out = tmp_path / "out"
    assert_user_error(capsys, _args(runs, house, rows, out), "rows.csv: row 2 (id b)", "--nav-text", "empty",
                      "row 3 (id a): id 'a' repeats row 1", "row 4 (id c): seed 'x': not a int")
    assert not out.exists()
    bad_room = tmp_path / "room.json"
    bad_room.write_text(json.dumps([{"room": "nope_Room-1", "nav_text": "walks"}]))
    assert_user_error(capsys, _args(runs, house, bad_room, out), "room.json: row 1 (id 1)", "no such room")
    bad_column = tmp_path / "column.json"
    bad_column.write_text(json.dumps([{"nav_txt": "walks"}]))
    assert_user_error(capsys, _args(runs, house, bad_column, out), "row 1", "unknown column(s) ['nav_txt']")
    assert_user_error(capsys, _args(runs, house, bad_room, out, "--skip-bad-rows"), "no row to generate (1 skipped)")
    ragged = tmp_path / "ragged.csv"
    ragged.write_text("id,nav_text\na,walks\nb,walks,more\n")
    assert_user_error(capsys, _args(runs, house, ragged, out), "ragged.csv: row 2 has more cells than the header")
    assert not out.exists()


def test_skip_bad_rows_counts_and_reports_them(runs, house, tmp_path, capsys):
    rows = _rows(tmp_path / "rows.csv", house, [("a", "a person walks to the chair", ""), ("b", "", "")])
    out = tmp_path / "out"
    status, stdout, err = run(capsys, *_args(runs, house, rows, out, "--skip-bad-rows"))
    assert status == 0, err
    assert (json.loads(stdout)["done"], json.loads(stdout)["skipped"]) == (1, 1)
    summary = _summary(out)
    assert summary.loc["b", "status"] == "skipped" and summary.loc["b", "reason"].startswith("no nav_text")
    assert not (out / "b").exists()


@pytest.mark.ray
def test_ray_backend_generates_the_rows(runs, house, tmp_path, capsys):
    pytest.importorskip("ray")
    out = tmp_path / "out"
    status, _, err = run(capsys, *_args(runs, house, _two_rows(tmp_path, house), out, "--backend", "ray",
                                        "--workers", "2"))
    assert status == 0, err
    assert set(_summary(out)["status"]) == {"done"}
    for row_id in ("a", "2"):
        assert GENERATED <= {p.name for p in (out / row_id).iterdir()}


def test_a_rerun_with_other_rows_is_refused_and_keeps_the_batch(runs, house, tmp_path, capsys):
    rows, out = _two_rows(tmp_path, house), tmp_path / "out"
    assert run(capsys, *_args(runs, house, rows, out))[0] == 0
    config = (out / "config.json").read_text()
    assert_user_error(capsys, _args(runs, house, rows, out, "--steps", "4"), str(out), "different plan")
    assert (out / "config.json").read_text() == config


def test_a_row_may_run_a_plan(runs, house, tmp_path, capsys):
    seat = next(item.instance_id for item in house[2].furniture if item.category == "armchair")
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps([{"sit": seat, "walk_text": "a person walks to the armchair"}]))
    rows = tmp_path / "rows.csv"
    rows.write_text(f"id,room,plan\nplanned,{house[2].room_id},{plan}\n")
    status, stdout, err = run(capsys, *_args(runs, house, rows, tmp_path / "out"))
    assert status == 0, err
    report = json.loads((tmp_path / "out" / "planned" / "report.json").read_text())
    assert [s["kind"] for s in report["steps"]] == ["walk", "sit"] and report["metrics"]["plan"]["seats"] == 1
    assert _summary(tmp_path / "out").loc["planned", "status"] == "done"
