import json
import shutil

import matplotlib.image
import numpy as np
import open3d as o3d
import pytest
import trimesh

from motion.formats.bvh import read_bvh
from motion.quality import off_skeleton_frames
from pipelines.generation.scene import is_seating
from sampaug.sdf import raycasting_scene
from tests.helpers.media import video_meta
from tests.helpers.tiny_runs import unloadable_runs
from tests.pipelines.cli_helpers import assert_user_error, run


def _args(runs, house, out, *extra):
    path, future, room = house
    return ["generate", "--runs", runs, "--front", path, "--future", future, "--room", room.room_id,
            "--nav-text", "a person walks to the chair", "--interact-text", "a person sits down", "--out", out,
            "--steps", "3", "--interaction-frames", "20", *extra]


def test_generate_samples_with_either_sampler_at_any_step_count_up_to_the_trained_ones(runs, house, tmp_path, capsys):
    motions = {}
    for sampler, steps in (("ddim", "1"), ("ddpm", "1"), ("ddpm", "3")):
        out = tmp_path / f"{sampler}{steps}"
        status, _, err = run(capsys, *_args(runs, house, out)[:-4], "--no-video", "--interaction-frames", "20",
                             "--steps", steps, "--sampler", sampler)
        assert status == 0, err
        report = json.loads((out / "report.json").read_text())
        assert (report["inputs"]["sampler"], report["inputs"]["steps"]) == (sampler, int(steps))
        motions[sampler + steps] = np.load(out / "motion.npy")
    assert not np.array_equal(motions["ddpm1"], motions["ddpm3"])
    assert_user_error(capsys, [*_args(runs, house, tmp_path / "many")[:-4], "--steps", "100000"],
                      "--steps 100000", "trained on")


def test_generate_writes_a_motion_from_the_start_to_seated_on_the_chair(runs, house, tmp_path, capsys):
    _, _, room = house
    status, out, err = run(capsys, *_args(runs, house, tmp_path / "out"))
    assert status == 0, err
    folder = tmp_path / "out"
    names = {"motion.npy", "features.npy", "motion.bvh", "topdown.png", "report.json", "config.json", "motion.mp4",
             "contact_sheet.png"}
    written = {p.name for p in folder.iterdir()}
    assert names <= written and "motion.gif" not in written
    report = json.loads((folder / "report.json").read_text())
    assert set(report["files"].values()) == written and report["files"]["video"] == "motion.mp4"
    assert report["files"]["contact_sheet"] == "contact_sheet.png"
    joints = np.load(folder / "motion.npy")
    meta, frames = video_meta(folder / "motion.mp4")  # H.264, 640 px, every frame
    assert meta["size"] == (640, 640) and meta["codec"] == "h264" and frames == len(joints)
    assert matplotlib.image.imread(folder / "contact_sheet.png").shape[:2] == (960, 1440)  # 3 x 2 of 480 px
    assert report["seconds"]["video"] > 0
    assert joints.shape == (report["num_frames"], 22, 3) and np.isfinite(joints).all()
    assert np.load(folder / "features.npy").shape == (len(joints), 263)
    assert not off_skeleton_frames(joints).any()  # walking, and sitting, on the dataset's skeleton
    bvh = read_bvh(folder / "motion.bvh", 20.0, up_axis="y").joints  # ours is y-up; the tiny models' poses fool the guess
    assert not off_skeleton_frames(bvh).any()
    assert {"scene", "navigation", "lifting", "interaction", "writing"} <= set(report["seconds"])
    assert report["seconds"]["model_loading"] > 0
    ranges = report["frame_ranges"]
    assert ranges["navigation"][0] == 0 and ranges["interaction"] == [ranges["navigation"][1] - 1, len(joints)]
    start = report["inputs"]["start_pose"]
    np.testing.assert_allclose(joints[0, 0, [0, 2]], [start[0], start[2]], atol=1e-4)
    chair = next(i for i in room.furniture if i.instance_id == report["inputs"]["chair"])
    # Independent check: a ray straight down from the last pelvis meets the chosen chair's mesh
    # (open3d on the raw placed mesh), a little below the pelvis.
    ray = np.array([[*joints[-1, 0], 0.0, -1.0, 0.0]], np.float32)
    hit = raycasting_scene(chair.mesh()).cast_rays(o3d.core.Tensor(ray))["t_hit"].numpy()[0]
    assert 0.05 < hit < 0.4
    assert report["metrics"]["interaction"]["pelvis_above_chair"]
    assert report["metrics"]["lifting"]["pelvis_off_trajectory_m"] < 1e-4
    # The interaction starts from the last lifted body itself, in the world frame.
    assert report["metrics"]["joins"]["navigation_to_interaction"]["start_offset_m"] < 1e-4


def test_generate_follows_a_user_path_with_blend_zero(runs, house, tmp_path, capsys):
    _, _, room = house
    status, _, err = run(capsys, *_args(runs, house, tmp_path / "a", "--no-video", "--blend", "0", "--seed", "3"))
    assert status == 0, err
    report = json.loads((tmp_path / "a" / "report.json").read_text())
    assert not {"motion.mp4", "contact_sheet.png"} & {p.name for p in (tmp_path / "a").iterdir()}
    assert not {"video", "contact_sheet"} & set(report["files"])
    assert report["metrics"]["navigation"]["collision_ratio"] == 0.0  # the route itself


def test_generate_with_the_walking_controls_keeps_the_body_on_the_skeleton(runs, house, tmp_path, capsys):
    plain, controlled = tmp_path / "plain", tmp_path / "controlled"
    assert run(capsys, *_args(runs, house, plain, "--no-video", "--blend-to", "time"))[0] == 0
    status, _, err = run(capsys, *_args(runs, house, controlled, "--no-video", "--blend-to", "time",
                                        "--clearance", "0.3", "--furniture-weight", "50"))
    assert status == 0, err
    config = json.loads((controlled / "config.json").read_text())
    assert config["clearance"] == 0.3 and config["furniture_weight"] == 50.0 and config["blend_to"] == "time"
    joints = np.load(controlled / "motion.npy")
    assert not off_skeleton_frames(joints).any()
    assert not np.array_equal(joints, np.load(plain / "motion.npy"))  # J_c's clearance moves the walk


@pytest.mark.parametrize("change, fragments", [
    ({"--room": "nope_Room-1"}, ["--room nope_Room-1", "no such room"]),
    ({"--target": "furniture/99"}, ["--target furniture/99", "no furniture instance"]),
    ({"--nav-text": " "}, ["--nav-text", "empty"]),
    ({"--interact-text": ""}, ["--interact-text", "empty"]),
    ({"--start": "-50,-50,0"}, ["--start -50,-50,0", "not on the walkable floor"]),
    ({"--start": "1,2"}, ["--start 1,2", "X,Z,YAW"]),
    ({"--nav-goal": "-50,-50,0"}, ["--nav-goal -50,-50,0", "not on walkable floor"]),
    ({"--sit-pose": "1,2,3"}, ["--sit-pose 1,2,3", "X,Y,Z,YAW"]),
    ({"--penetration-weight": "-1"}, ["--penetration-weight -1.0", "must be >= 0"]),
    ({"--nav-goal-weight": "-30"}, ["--nav-goal-weight -30.0", "must be >= 0"]),
    ({"--clearance": "-0.2"}, ["--clearance -0.2", "must be >= 0"]),
    ({"--furniture-weight": "-1"}, ["--furniture-weight -1.0", "must be >= 0"]),
])
def test_generate_refuses_bad_inputs_before_loading_a_model(house, tmp_path, capsys, change, fragments):
    runs = unloadable_runs(tmp_path)  # loading any model would fail with another error
    args = _args(runs, house, tmp_path / "x")
    for flag, value in change.items():
        args.append(f"{flag}={value}")
    assert_user_error(capsys, args, *fragments)
    assert not (tmp_path / "x").exists()


def test_generate_refuses_bad_paths_and_seatless_targets(house, tmp_path, capsys):
    _, _, room = house
    runs = unloadable_runs(tmp_path)
    bad = tmp_path / "bad.csv"
    bad.write_text("x,z\n1,nan\n2,2\n")
    assert_user_error(capsys, _args(runs, house, tmp_path / "x", "--path", bad), "--path", "bad.csv", "NaN")
    short = tmp_path / "short.csv"
    short.write_text("1,1\n")
    assert_user_error(capsys, _args(runs, house, tmp_path / "x", "--path", short), "short.csv", "at least 2")
    table = next(i for i in room.furniture if not is_seating(i) and i.blocks_walking)
    assert_user_error(capsys, _args(runs, house, tmp_path / "x", "--target", table.instance_id),
                      f"--target {table.instance_id}", "not seating furniture")
    chair = next(i for i in room.furniture if is_seating(i))
    future = tmp_path / "future"
    shutil.copytree(house[1], future)
    post = trimesh.creation.box((0.1, 1.2, 0.1))
    post.apply_translation([0.0, 0.6, 0.0])
    post.export(future / chair.model_id / "raw_model.obj")  # a "chair" that is a post
    args = _args(runs, house, tmp_path / "x", "--target", chair.instance_id)
    args[args.index("--future") + 1] = future
    assert_user_error(capsys, args, f"--target {chair.instance_id}", "has no seat")
    assert_user_error(capsys, _args(tmp_path / "runs" / "nav-scene", house, tmp_path / "x"), "--runs", "last.pt")


def test_the_sit_takes_over_the_walks_last_frames_or_starts_from_its_last_with_join_frames_zero(runs, house, tmp_path,
                                                                                               capsys):
    reports = {}
    for frames in ("0", "6"):
        out = tmp_path / frames
        status, _, err = run(capsys, *_args(runs, house, out, "--no-video", "--join-frames", frames))
        assert status == 0, err
        reports[frames] = json.loads((out / "report.json").read_text())
        joints = np.load(out / "motion.npy")
        assert not off_skeleton_frames(joints).any()
    plain, faded = reports["0"], reports["6"]
    assert plain["num_frames"] == faded["num_frames"]  # the sit lasts its 20 frames after the fade
    walk, sit = faded["frame_ranges"]["navigation"], faded["frame_ranges"]["interaction"]
    assert walk[1] == plain["frame_ranges"]["navigation"][1] - 6 and sit[1] - sit[0] == 20 + 6
    joins = {k: r["metrics"]["joins"]["navigation_to_interaction"] for k, r in reports.items()}
    assert joins["0"]["overlap_frames"] == 0 and joins["6"]["overlap_frames"] == 6
    assert joins["6"]["start_offset_m"] < 1e-4  # the sit starts on the walk's frame it takes over from
    assert_user_error(capsys, [*_args(runs, house, tmp_path / "x"), "--join-frames", "-1"], "--join-frames -1", ">= 0")
