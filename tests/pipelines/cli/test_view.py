"""`python -m pipelines view`: pages of dataset rows, samples rows and generate folders, the
blind order of a perceptual study, and the one-line user errors."""

import json
import re

import numpy as np

from contract.dataset import open_dataset
from contract.parquet import write_table_file
from contract.tables import BODY_SAMPLES
from tests.pipelines.cli_helpers import assert_user_error, run


def _page_panels(path):
    data = re.search(r'<script id="data" type="application/json">(.*?)</script>', path.read_text(), re.S).group(1)
    return json.loads(data)["panels"]


def _pair(data):
    return open_dataset(data / "loco3dfront").table("pairs").to_pylist()[0]


def _body_samples(tmp_path, pair):
    path = tmp_path / "lift" / "test_samples.parquet"
    write_table_file(path, [{"sample_id": pair["sample_id"], "text": "walk", "num_frames": pair["num_frames"],
                             "features": pair["features"], "root": pair["root"], "joints": pair["joints_world"],
                             "joints_world": pair["joints_world"],
                             "joints_network": pair["joints_world"]}], BODY_SAMPLES)
    return path


def test_view_writes_a_page_of_a_pair(capsys, view_data, tmp_path):
    pair = _pair(view_data)
    out = tmp_path / "pair.html"
    status, stdout, _ = run(capsys, "view", "--data", view_data, "--sample-id", pair["sample_id"], "--out", out)
    assert status == 0
    summary = json.loads(stdout)
    assert summary["bytes"] == out.stat().st_size and summary["panels"] == [pair["sample_id"]]
    (panel,) = _page_panels(out)
    assert panel["frames"] == pair["num_frames"] and panel["room"] == 0


def test_view_shows_ground_truth_beside_samples_and_blinds_them(capsys, view_data, tmp_path):
    samples = _body_samples(tmp_path, _pair(view_data))
    out, key = tmp_path / "pair.html", tmp_path / "key.json"
    argv = ["view", samples, "--row", "0", "--data", view_data, "--ground-truth", "--out", out]
    assert run(capsys, *argv)[0] == 0
    assert [p["title"] for p in _page_panels(out)] == ["ground truth", "lift (body_samples)"]
    assert run(capsys, *argv, "--blind", key, "--seed", "3")[0] == 0
    answer = json.loads(key.read_text())
    assert [p["title"] for p in _page_panels(out)] == ["A", "B"]
    assert sorted(answer["panels"].values()) == ["ground truth", "lift (body_samples)"]
    assert "ground truth" not in out.read_text().split('id="data"')[1]  # the key stays apart


def test_view_shows_a_generate_folder(capsys, tmp_path):
    folder = tmp_path / "gen"
    folder.mkdir()
    np.save(folder / "motion.npy", np.zeros((10, 22, 3), np.float32))
    out = tmp_path / "gen.html"
    assert run(capsys, "view", folder, "--out", out)[0] == 0
    assert _page_panels(out)[0]["room"] is None


def test_view_user_errors(capsys, view_data, tmp_path):
    out = tmp_path / "v.html"
    assert_user_error(capsys, ["view", "--out", out], "give SOURCE")
    assert_user_error(capsys, ["view", "--data", view_data, "--sample-id", "nope", "--out", out],
                      "--sample-id nope", "no such row")
    assert_user_error(capsys, ["view", "--data", view_data, "--sample-id", "x", "--out", tmp_path / "v.png"],
                      "--out", "expected a .html file")
    assert_user_error(capsys, ["view", tmp_path, "--out", out], "SOURCE", "lacks motion.npy")
    assert_user_error(capsys, ["view", tmp_path / "missing.parquet", "--out", out], "no such file")
    samples = _body_samples(tmp_path, _pair(view_data))
    assert_user_error(capsys, ["view", samples, "--ground-truth", "--out", out], "--ground-truth", "--data")
    assert_user_error(capsys, ["view", samples, "--row", "0", "--sample-id", "x", "--out", out], "give one")
