import json
from pathlib import Path

import numpy as np
import pytest

from model.nav.goals import Pose
from model.nav.paths import WalkGrid
from motion.quality import off_skeleton_frames
from pipelines.checks import UsageError
from pipelines.generation.plan import STAND_UP_STEP_M, STAND_UP_TEXT, plan_legs, read_plan, standing_pose
from pipelines.generation.scene import is_seating, room_grid
from pipelines.viewer.scene import HIGHLIGHT, generate_panel
from tests.pipelines.cli_helpers import assert_user_error, run


def _write(tmp_path: Path, steps, name: str = "plan.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(steps))
    return path


def _legs(house, plan: Path, start: str = "auto", nav_text: str = "a person walks", interact_text: str = "a person sits"):
    path, future, room = house
    return plan_legs(read_plan(plan, nav_text, interact_text), *room_grid(path, future, room.room_id), future, start,
                     0.4, 196, plan)


def _two_seats(house, tmp_path) -> tuple[str, str]:
    """Two seats of the room that a plan sit A -> stand up -> walk -> sit B accepts."""
    _, _, room = house
    seats = [item.instance_id for item in room.furniture if is_seating(item)]
    for a in seats:
        for b in seats:
            if a == b:
                continue
            try:
                _legs(house, _write(tmp_path, [{"sit": a}, {"stand_up": True}, {"walk_to": b}, {"sit": b}], "try.json"))
            except UsageError:
                continue
            return a, b
    pytest.skip("no two seats of the fixture room take the plan")


@pytest.mark.parametrize("content, message", [
    ("not json", "not JSON"),
    ("[]", "non-empty list of steps"),
    ('[{"sit": "furniture/0/0", "walk_to": "furniture/0/0"}]', "step 1: a step has exactly one of"),
    ('[{"sit": "furniture/0/0", "speed": 2}]', "step 1: a step has exactly one of"),
    ('[{"sit": "furniture/0/0"}, {"stand_up": false}]', "step 2: stand_up takes true"),
    ('[{"walk_to": "1,2,90", "walk_text": "x"}]', "step 1: walk_text belongs to a sit step"),
    ('[{"walk_to": "1,2"}]', "step 1: walk_to 1,2: expected X,Z,YAW"),
    ('[{"walk_to": 3}]', "step 1: walk_to takes"),
    ('[{"walk_to": "1,x,90"}]', "expected X,Z,YAW"),
    ('[{"sit": "furniture/0/0", "text": ""}]', "step 1: 'text' must be a non-empty text"),
    ('[5]', "step 1: a step is an object"),
])
def test_a_bad_plan_file_is_refused_naming_the_file_and_the_step(tmp_path, content, message):
    plan = tmp_path / "bad.json"
    plan.write_text(content)
    with pytest.raises(UsageError, match=message) as error:
        read_plan(plan, "a person walks", "a person sits")
    assert str(plan) in str(error.value)


def test_steps_take_their_texts_or_the_defaults(tmp_path):
    steps = read_plan(_write(tmp_path, {"steps": [{"sit": "furniture/0/0"}, {"stand_up": True},
                                                  {"walk_to": [1.0, 2.0, 90]}, {"walk_to": "auto", "text": "run"}]}),
                      "walk", "sit")
    assert [(s.kind, s.text) for s in steps] == [("sit", "sit"), ("stand_up", STAND_UP_TEXT), ("walk_to", "walk"),
                                                 ("walk_to", "run")]
    assert steps[0].walk_text == "walk" and steps[0].target == "furniture/0/0"
    assert steps[2].pose == pytest.approx((1.0, 2.0, np.radians(90)))
    assert steps[3].target == "auto" and steps[3].pose is None


def test_a_plan_between_two_seats_stands_up_and_walks_between_them(house, tmp_path):
    a, b = _two_seats(house, tmp_path)
    legs = _legs(house, _write(tmp_path, [{"sit": a}, {"stand_up": True}, {"walk_to": b}, {"sit": b}]))
    assert [(leg.kind, leg.step, leg.implied) for leg in legs] == [
        ("walk", 1, True), ("sit", 1, False), ("stand_up", 2, False), ("walk", 3, False), ("sit", 4, False)]
    assert legs[1].scene.chair.instance_id == a and legs[4].scene.chair.instance_id == b
    # The second walk starts where the person stands up, in front of seat a, and ends in front of b.
    standing = standing_pose(legs[2].scene.grid, legs[2].scene.seated, 0.9)
    np.testing.assert_allclose(legs[3].scene.route[0], standing.position[[0, 2]])
    np.testing.assert_allclose(legs[3].scene.route[-1], legs[4].scene.nav_goal.position[[0, 2]])
    # Sitting on b straight after sitting on a: the stand-up and the walk are implied.
    implied = _legs(house, _write(tmp_path, [{"sit": a}, {"sit": b}], "short.json"))
    assert [(leg.kind, leg.implied) for leg in implied] == [("walk", True), ("sit", False), ("stand_up", True),
                                                            ("walk", True), ("sit", False)]
    assert implied[2].text == STAND_UP_TEXT


def test_plan_mistakes_are_refused_before_any_model_loads(house, tmp_path):
    a, _ = _two_seats(house, tmp_path)
    with pytest.raises(UsageError, match="step 3: stand_up, but the person is not seated"):
        _legs(house, _write(tmp_path, [{"sit": a}, {"stand_up": True}, {"stand_up": True}]))
    with pytest.raises(UsageError, match="step 2: sit furniture/9/9: no furniture instance"):
        _legs(house, _write(tmp_path, [{"sit": a}, {"sit": "furniture/9/9"}]))
    with pytest.raises(UsageError, match="step 2: walk_to .* is not on the walkable floor"):
        _legs(house, _write(tmp_path, [{"sit": a}, {"walk_to": "-50,-50,0"}]))
    with pytest.raises(UsageError, match="--start auto: the plan names no seat"):
        _legs(house, _write(tmp_path, [{"walk_to": "1,1,0"}]))
    with pytest.raises(UsageError, match="has no text"):
        _legs(house, _write(tmp_path, [{"sit": a}]), nav_text="")


def test_standing_pose_is_ahead_of_the_seated_pelvis_on_free_floor():
    walkable = np.ones((40, 40), bool)
    grid = WalkGrid(walkable, 0.05, 0.0, 0.0)
    seated = Pose(np.array([1.0, 0.5, 0.5]), 0.0)  # facing +z
    standing = standing_pose(grid, seated, 0.9)
    np.testing.assert_allclose(standing.position, [1.0, 0.9, 0.5 + STAND_UP_STEP_M])
    assert standing.yaw == 0.0
    walkable[: int((0.5 + STAND_UP_STEP_M + 0.12) / 0.05)] = False  # the floor just ahead is blocked
    further = standing_pose(WalkGrid(walkable, 0.05, 0.0, 0.0), seated, 0.9)
    assert STAND_UP_STEP_M < further.position[2] - 0.5 <= 1.0 and WalkGrid(walkable, 0.05, 0.0, 0.0).free(
        further.position[[0, 2]])
    walkable[:] = False
    walkable[:, 34:] = True  # only the floor to the seat's left (+x) is free: a chair at its table
    aside = standing_pose(WalkGrid(walkable, 0.05, 0.0, 0.0), seated, 0.9)
    assert aside.position[0] - 1.0 >= 0.7 * STAND_UP_STEP_M and aside.yaw == 0.0  # out to the side, still facing +z
    walkable[:] = False
    walkable[-1, :] = True  # free floor only 1.45 m ahead, beyond reach: none within 1 m
    assert standing_pose(WalkGrid(walkable, 0.05, 0.0, 0.0), seated, 0.9) is None


def test_generate_plan_sits_stands_up_walks_and_sits_again(runs, house, tmp_path, capsys):
    path, future, room = house
    a, b = _two_seats(house, tmp_path)
    plan = _write(tmp_path, [{"sit": a, "walk_text": "a person walks to the armchair"}, {"stand_up": True},
                             {"walk_to": b, "text": "a person walks to the other seat"}, {"sit": b}])
    out = tmp_path / "out"
    status, _, err = run(capsys, "generate", "--runs", runs, "--front", path, "--future", future, "--room", room.room_id,
                         "--plan", plan, "--interact-text", "a person sits down", "--out", out, "--steps", "3",
                         "--interaction-frames", "20", "--stand-up-frames", "16", "--no-video")
    assert status == 0, err
    report = json.loads((out / "report.json").read_text())
    joints = np.load(out / "motion.npy")
    steps = report["steps"]
    assert [s["kind"] for s in steps] == ["walk", "sit", "stand_up", "walk", "sit"]
    assert [s["text"] for s in steps] == ["a person walks to the armchair", "a person sits down", STAND_UP_TEXT,
                                          "a person walks to the other seat", "a person sits down"]
    ranges = [s["frame_range"] for s in steps]
    assert ranges[0][0] == 0 and ranges[-1][1] == len(joints) == report["num_frames"]
    assert all(nxt[0] == prev[1] - 1 for prev, nxt in zip(ranges, ranges[1:]))  # each starts on the last frame before
    joins = report["metrics"]["joins"]
    assert len(joins) == 4
    # A sit after a walk takes over its last frames (the crossfade) and lasts that much longer.
    overlaps = [j["overlap_frames"] for j in joins]
    assert overlaps[0] > 0 and overlaps[3] > 0 and overlaps[1] == overlaps[2] == 0
    assert ranges[1][1] - ranges[1][0] == 20 + overlaps[0] and ranges[2][1] - ranges[2][0] == 16
    assert report["inputs"]["chairs"] == [a, b] and report["inputs"]["chair"] == b
    # Each segment starts on the frame the one before ended in: the pelvis exactly. The legs of
    # these tiny 3-step models point anywhere (sideways at hip height): the hip-range limit turns
    # them by up to 1.2 m, and HumanML3D's features of such a body give its legs back up to 1.9 m
    # off (`body_vectors`), so a leg may differ by less than its reach twice over; in the trained
    # runs' bench plans the offset is at most 0.009 m.
    assert all(join["start_offset_m"] < 2.5 for join in joins), [j["start_offset_m"] for j in joins]
    assert all(join["pelvis_step_m"] < 0.5 for join in joins)
    assert joins[0]["start_offset_m"] < 1e-4 and joins[1]["start_offset_m"] < 1e-4
    assert not off_skeleton_frames(joints).any() and np.isfinite(joints).all()
    assert np.load(out / "features.npy").shape == (len(joints), 263)
    summary = report["metrics"]["plan"]
    assert summary["seats"] == 2 and summary["joins"] == 4
    assert all(s["seconds"] for s in steps) and report["seconds"]["interaction"] > 0
    # The walk after standing up starts from rest (`ease_in`): its first pelvis step is a fraction of its later ones.
    walk = np.linalg.norm(np.diff(joints[slice(*ranges[3]), 0, :], axis=0), axis=-1)
    assert walk[0] < 0.5 * walk[8:12].mean()
    assert steps[2]["metrics"]["standing_pelvis_error_m"] < 0.05  # the sampler imposes its goal pelvis
    assert all(0 <= s["metrics"]["pelvis_off_floor_ratio"] <= 1 for s in steps if s["kind"] != "walk")
    panel = generate_panel(out)  # the viewer reads the folder, both seats highlighted
    assert len(panel.joints) == len(joints) and panel.surroundings is not None
    highlighted = {name for name, mesh in panel.surroundings.meshes.geometry.items()
                   if tuple(int(c) for c in mesh.visual.material.baseColorFactor[:3]) == tuple(HIGHLIGHT)}
    assert highlighted == {a, b}


def test_generate_plan_refuses_the_options_of_a_single_walk(runs, house, tmp_path, capsys):
    path, future, room = house
    plan = _write(tmp_path, [{"sit": "auto"}])
    assert_user_error(capsys, ["generate", "--runs", runs, "--front", path, "--future", future, "--room", room.room_id,
                               "--plan", plan, "--target", "furniture/0/0", "--out", tmp_path / "o"],
                      "--target belong to a single walk and sit")
    assert_user_error(capsys, ["generate", "--runs", runs, "--front", path, "--future", future, "--room", room.room_id,
                               "--plan", tmp_path / "missing.json", "--out", tmp_path / "o"], "missing.json")


def test_generate_plan_walks_to_poses_without_a_seat(runs, house, tmp_path, capsys):
    path, future, room = house
    _, _, grid = room_grid(path, future, room.room_id)
    rows, cols = np.nonzero(grid.clearance >= 0.5)
    centres = grid.centre(np.stack([rows, cols], axis=-1))
    start = centres[0]
    goal = centres[int(np.argmax(np.linalg.norm(centres - start, axis=-1)))]
    plan = _write(tmp_path, [{"walk_to": f"{goal[0]},{goal[1]},90"}])
    out = tmp_path / "walk"
    status, _, err = run(capsys, "generate", "--runs", runs, "--front", path, "--future", future, "--room", room.room_id,
                         "--plan", plan, "--nav-text", "a person walks", "--start", f"{start[0]},{start[1]},0",
                         "--out", out, "--steps", "3", "--no-video")
    assert status == 0, err
    report = json.loads((out / "report.json").read_text())
    assert [s["kind"] for s in report["steps"]] == ["walk"] and report["metrics"]["joins"] == []
    assert report["inputs"]["chairs"] == [] and report["metrics"]["plan"]["seats"] == 0
    assert report["steps"][0]["metrics"]["navigation"]["arrival_error_m"] < 1.0
