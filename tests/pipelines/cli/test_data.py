"""`python -m pipelines` data commands: synth, rooms, show-room, render, schema, build options and
the one-line user errors of each."""

import json
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from motion.formats.bvh import read_bvh
from motion.formats.humanml3d import read_humanml3d, read_split
from motion.mirror import mirror_caption
from motion.synth.dataset import split_of, take_id, take_seed_key
from motion.synth.sitting import synthesize_sitting_take
from tests.helpers import sources
from tests.loco3dfront.fixtures.rooms import MINIMAL_DIR
from tests.pipelines.cli_helpers import assert_user_error, run

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def synth_dir(tmp_path_factory):
    from pipelines.cli.main import main

    out = tmp_path_factory.mktemp("synth")
    assert main(["synth", "--out", str(out), "--clips", "6", "--takes", "1", "--seed", "5"]) == 0
    return out


def test_humanml3d_folder_reads_back_with_mirrors_and_splits(synth_dir):
    root = synth_dir / "HumanML3D"
    result = read_humanml3d(root, split="all", strict=True)
    ids = sorted(c.motion_id for c in result.clips)
    assert len(ids) == 12 and sum(i.startswith("M") for i in ids) == 6
    by_id = {c.motion_id: c for c in result.clips}
    for motion_id in [i for i in ids if not i.startswith("M")]:
        clip, mirrored = by_id[motion_id], by_id["M" + motion_id]
        assert clip.features.shape == (len(clip.joints), 263)
        texts = [c.text for c in clip.captions]
        assert [c.text for c in mirrored.captions] == [mirror_caption(t) for t in texts]
        # A mirror negates x: the lateral travel is opposite (up to the drift of HumanML3D's
        # recovery on turning clips and its slightly asymmetric target skeleton).
        x, mx = clip.joints[-1, 0, 0], mirrored.joints[-1, 0, 0]
        assert abs(x + mx) < 0.05 + 0.25 * abs(x)
    splits = {s: set(read_split(root, s)) for s in ("train", "val", "test")}
    assert set().union(*splits.values()) == set(ids)
    assert sum(len(s) for s in splits.values()) == len(ids)
    for motion_id in ids:
        assert motion_id in splits[split_of(motion_id.removeprefix("M"))]


def test_samp_takes_read_back_as_bvh_with_sidecars(synth_dir):
    name = take_id(0)
    bvh = read_bvh(synth_dir / "SAMP" / f"{name}.bvh", target_fps=20)
    take = synthesize_sitting_take(name, 5, seed_key=take_seed_key(0))
    assert bvh.joints.shape == take.joints.shape
    np.testing.assert_allclose(bvh.joints, take.joints, atol=1e-3)
    sidecar = json.loads((synth_dir / "SAMP" / f"{name}.json").read_text())
    assert sidecar == json.loads(json.dumps(take.sidecar))
    assert {p["name"] for p in sidecar["phases"]} >= {"walking", "sitting_down", "seated", "standing_up"}


def test_synth_workers_do_not_change_the_output(synth_dir, tmp_path, capsys):
    assert run(capsys, "synth", "--out", tmp_path, "--clips", 6, "--takes", 0, "--seed", 5, "--workers", 2)[0] == 0
    for name in ("000003.npy", "M000005.npy"):
        a = np.load(synth_dir / "HumanML3D" / "new_joint_vecs" / name)
        b = np.load(tmp_path / "HumanML3D" / "new_joint_vecs" / name)
        assert a.tobytes() == b.tobytes()


def test_render_and_its_user_errors(synth_dir, tmp_path, capsys):
    npy = synth_dir / "HumanML3D" / "new_joints" / "000000.npy"
    gif, png = tmp_path / "a.gif", tmp_path / "a.png"
    short = tmp_path / "short.npy"
    np.save(short, np.load(npy)[:6])
    assert run(capsys, "render", short, "--out", gif, "--strip", png)[0] == 0
    assert gif.stat().st_size > 0 and png.stat().st_size > 0
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((4, 5)))
    assert_user_error(capsys, ["render", bad, "--out", gif], "bad.npy", "(4, 5)")
    assert_user_error(capsys, ["render", tmp_path / "none.npy", "--out", gif], "none.npy: no such file")
    assert_user_error(capsys, ["render", short, "--out", tmp_path / "a.txt"], "--out", "a.txt", ".gif or .mp4")


def test_synth_user_errors(tmp_path, capsys):
    assert_user_error(capsys, ["synth", "--out", tmp_path, "--clips", "-1"], "--clips -1: must be >= 0")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert_user_error(capsys, ["synth", "--out", blocker], "--out", "exists and is not a folder")


def test_rooms_then_show_room(tmp_path, capsys):
    status, out, _ = run(capsys, "rooms", "--out", tmp_path / "d", "--houses", 1, "--seed", 2, "--variants-per-kind", 1)
    summary = json.loads(out)
    assert status == 0 and summary["houses"] == 1 and summary["rooms"] >= 1
    house = next((tmp_path / "d" / "3D-FRONT").glob("*.json"))
    instance = json.loads(house.read_text())["scene"]["room"][0]["instanceid"]
    png = tmp_path / "room.png"
    assert run(capsys, "show-room", house, "--room", instance, "--out", png)[0] == 0
    assert iio.imread(png).ndim == 3
    assert_user_error(capsys, ["rooms", "--out", tmp_path / "e", "--houses", 0], "--houses 0: must be > 0")


def test_show_room_reports_skips_and_errors(tmp_path, capsys):
    house = MINIMAL_DIR / "3D-FRONT" / "minimal_house.json"
    status, out, _ = run(capsys, "show-room", house, "--room", "LivingRoom-7", "--out", tmp_path / "a.png", "--mirrored")
    assert status == 0 and json.loads(out)["skips"]["missing_model"] == 1
    assert_user_error(capsys, ["show-room", house, "--room", "Library-9", "--out", tmp_path / "b.png"], "jid-broken")
    assert_user_error(capsys, ["show-room", house, "--room", "Nope-1", "--out", tmp_path / "c.png"],
                      "minimal_house.json: no room 'Nope-1'")
    assert_user_error(capsys, ["show-room", tmp_path / "none.json", "--room", "x", "--out", tmp_path / "d.png"],
                      "none.json: no such file")
    assert_user_error(capsys, ["show-room", house, "--room", "LivingRoom-7", "--out", tmp_path / "e.jpg"],
                      "--out", "expected a .png file")


def test_schema_command_writes_the_committed_docs(tmp_path, capsys):
    status, out, _ = run(capsys, "schema")
    assert status == 0 and out == (REPO / "docs" / "schema.md").read_text(), \
        "docs/schema.md is stale: run `python -m pipelines schema --out docs/schema.md`"
    assert run(capsys, "schema", "--out", tmp_path / "s.md")[0] == 0
    assert (tmp_path / "s.md").read_text() == out
    assert_user_error(capsys, ["schema", "--out", tmp_path / "s.txt"], "--out", "expected a .md file")


def test_build_options_reach_the_config_and_executor(monkeypatch, tmp_path, capsys):
    seen = {}

    def fake_build(config, executor, allow_empty):
        seen.update(config=config, executor=executor, allow_empty=allow_empty)
        return {"dataset": "sampaug", "seconds": 0.0}

    sources.write_sitting_takes(tmp_path / "SAMP", takes=1)
    (tmp_path / "F").mkdir()
    (tmp_path / "F" / "model_info.json").write_text("[]")
    for folder in ("smplx", "labels"):
        (tmp_path / folder).mkdir()
    (tmp_path / "test.txt").write_text("armchair001\n")
    monkeypatch.setattr("pipelines.build.sampaug.timed_build", fake_build)
    status, out, _ = run(capsys, "build", "sampaug", "--samp", tmp_path / "SAMP", "--future", tmp_path / "F",
                         "--out", tmp_path / "out", "--smplx-model", tmp_path / "smplx", "--labels", tmp_path / "labels",
                         "--max-takes", 3, "--seed", 7, "--workers", 2, "--backend", "ray", "--chairs-per-group", 4,
                         "--test-takes", tmp_path / "test.txt", "--allow-empty")
    assert status == 0 and json.loads(out)["dataset"] == "sampaug"
    config, executor = seen["config"], seen["executor"]
    assert config.smplx_model == str(tmp_path / "smplx") and config.labels == str(tmp_path / "labels")
    assert config.annotations is None and config.max_takes == 3 and config.seed == 7
    assert config.chairs_per_group == 4 and seen["allow_empty"] is True
    assert config.test_takes == str(tmp_path / "test.txt")
    assert executor.backend == "ray" and executor.workers == 2


def test_build_user_errors_name_the_option_and_path(tmp_path, capsys):
    front, future = sources.write_houses(tmp_path / "src", houses=1)
    humanml3d = sources.write_locomotion(tmp_path / "src", clips=1, splits={})
    out = tmp_path / "out"
    loco = ["build", "loco3dfront", "--humanml3d", humanml3d, "--front", front, "--future", future, "--out", out]
    assert_user_error(capsys, ["build", "loco3dfront", "--humanml3d", "/nonexistent", "--front", front,
                               "--future", future, "--out", out], "--humanml3d /nonexistent: no such folder")
    assert_user_error(capsys, [*loco[:3], front, *loco[4:]], "--humanml3d", "lacks new_joints, texts")
    (humanml3d / "all.txt").rename(tmp_path / "all.txt")
    assert_user_error(capsys, loco, "--humanml3d", "none of the split files")
    (tmp_path / "all.txt").rename(humanml3d / "all.txt")
    assert_user_error(capsys, [*loco[:5], tmp_path, *loco[6:]], "--front", "no *.json files")
    assert_user_error(capsys, [*loco[:7], front, *loco[8:]], "--future", "lacks model_info.json")
    assert_user_error(capsys, [*loco, "--workers", 0], "--workers 0: must be > 0")
    for name in ("train.txt", "test.txt"):
        (humanml3d / name).write_text("000000\n")
    assert_user_error(capsys, loco, f"id 000000 is listed in {humanml3d / 'train.txt'} and {humanml3d / 'test.txt'}")
    assert not out.exists()
    samp = ["build", "sampaug", "--samp", tmp_path, "--future", future, "--out", out]
    assert_user_error(capsys, samp, "--samp", "no takes (*.bvh or *_stageII.pkl)")
    sources.write_sitting_takes(tmp_path / "SAMP", takes=1)
    assert_user_error(capsys, [*samp[:3], tmp_path / "SAMP", *samp[4:], "--labels", tmp_path / "no-labels"],
                      "--labels", "no-labels: no such folder")
    (tmp_path / "test-takes.txt").write_text(f"{take_id(0)}\nsit999\n")
    assert_user_error(capsys, [*samp[:3], tmp_path / "SAMP", *samp[4:], "--test-takes", tmp_path / "test-takes.txt"],
                      "test-takes.txt: lists takes the SAMP folder does not hold: sit999")
    assert_user_error(capsys, ["datasets", "--data", humanml3d / "all.txt"], "--data", "exists and is not a folder")


def test_a_build_with_no_rows_fails_with_the_reasons_counted(tmp_path, capsys):
    """One house and one clip whose split has no rooms: every clip is rejected."""
    front, future = sources.write_houses(tmp_path / "src", houses=1)
    humanml3d = sources.write_locomotion(tmp_path / "src", clips=1)
    (humanml3d / "texts" / "000000.txt").write_text("a person stands still.#a/DET#0.0#0.0\n")
    argv = ["build", "loco3dfront", "--humanml3d", humanml3d, "--front", front, "--future", future,
            "--out", tmp_path / "out", "--no-progress"]
    line = assert_user_error(capsys, argv, "out: the build wrote no pairs rows", "--allow-empty")
    assert "selection_dropped" in line or "rejects" in line
    status, out, _ = run(capsys, *argv, "--allow-empty")
    assert status == 0 and sum(json.loads(out)["pairs"].values()) == 0


def test_inspect_without_a_build_says_what_to_do(tmp_path, capsys):
    assert_user_error(capsys, ["inspect", "pair", "x", "--data", tmp_path, "--out", tmp_path / "p.png"],
                      "loco3dfront: no manifest.json; run `make datasets`")
    assert_user_error(capsys, ["inspect", "sample", "x", "--data", tmp_path, "--out", tmp_path / "p.gif"],
                      "--out", "expected a .png file")
