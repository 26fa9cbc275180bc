"""Sitting takes: phases, seat contact, styles, plausibility, sidecar."""

import json
from functools import lru_cache

import numpy as np

from motion import quality
from motion.skeleton import bone_lengths
from motion.synth.seated import PELVIS_ABOVE_SEAT
from motion.synth.sitting import synthesize_sitting_take

SEED = 3
TAKES = ("take000", "take001", "take002")


@lru_cache(maxsize=None)
def take(take_id: str):
    return synthesize_sitting_take(take_id, SEED)


def phases(t, name):
    return [p for p in t.sidecar["phases"] if p["name"] == name]


def test_deterministic_and_json_sidecar():
    a, b = take("take000"), synthesize_sitting_take("take000", SEED)
    assert a.joints.tobytes() == b.joints.tobytes() and a.sidecar == b.sidecar
    assert json.loads(json.dumps(a.sidecar)) == a.sidecar


def test_duration_seat_and_contiguous_phases():
    for take_id in TAKES:
        t = take(take_id)
        n = len(t.joints)
        assert 20 * 20 <= n <= 62 * 20 and t.sidecar["num_frames"] == n
        assert 0.35 <= t.sidecar["seat"]["height"] <= 0.75
        spans = [(p["start_frame"], p["end_frame"]) for p in t.sidecar["phases"]]
        assert spans[0][0] == 0 and spans[-1][1] == n
        assert all(a[1] == b[0] and a[0] < a[1] for a, b in zip(spans, spans[1:]))
        names = [p["name"] for p in t.sidecar["phases"]]
        for i, name in enumerate(names):
            if name == "sitting_down":
                assert names[i - 1] == "turning" and names[i + 1: i + 3] == ["seated", "standing_up"]
        assert len(phases(t, "seated")) >= 1


def test_seated_on_the_seat_and_standing_tall_while_walking():
    for take_id in TAKES:
        t = take(take_id)
        seat = np.array(t.sidecar["seat"]["position"])
        for p in phases(t, "seated"):
            pelvis = t.joints[p["start_frame"]: p["end_frame"], 0]
            np.testing.assert_allclose(pelvis[:, 1], seat[1] + PELVIS_ABOVE_SEAT, atol=0.01)
            assert np.linalg.norm(pelvis[:, [0, 2]] - seat[[0, 2]], axis=1).max() < 0.1
            # Seated facing: the knees are in front of the pelvis along the seat's facing.
            facing = np.array(t.sidecar["seat"]["facing_direction"])
            knees = t.joints[p["start_frame"]: p["end_frame"], [4, 5]].mean(axis=1)
            assert np.all((knees - pelvis) @ facing > 0.15)
        for p in phases(t, "walking"):
            assert t.joints[p["start_frame"]: p["end_frame"], 0, 1].min() > 0.75


def test_styles_lie_within_seated_phases_and_are_captioned():
    words = {"hands_on_lap": ("lap", "thighs"), "arms_crossed": ("arms",), "leaning_back": ("leans", "leaning"),
             "legs_crossed": ("leg",)}
    for take_id in TAKES:
        t = take(take_id)
        seated = [(p["start_frame"], p["end_frame"]) for p in phases(t, "seated")]
        for s in t.sidecar["styles"]:
            assert any(a <= s["start_frame"] < s["end_frame"] <= b for a, b in seated)
            assert all(any(w in c for w in words[s["style"]]) for c in t.captions)


def test_arms_crossed_puts_wrists_in_front_of_the_chest():
    for take_id in ("take000", "take001", "take002", "take003", "take005"):
        t = take(take_id)
        facing = np.array(t.sidecar["seat"]["facing_direction"])
        for s in t.sidecar["styles"]:
            if s["style"] != "arms_crossed":
                continue
            mid = (s["start_frame"] + s["end_frame"]) // 2
            pose = t.joints[mid]
            # Each wrist crosses the body's midline, in front of the chest.
            left_axis = np.cross([0.0, 1.0, 0.0], facing)
            assert (pose[20] - pose[9]) @ left_axis < 0 < (pose[21] - pose[9]) @ left_axis
            assert np.all((pose[[20, 21]] - pose[9]) @ facing > 0.1)
            return
    raise AssertionError("no arms_crossed style in the sampled takes")


def test_takes_are_physically_plausible():
    for take_id in TAKES:
        j = take(take_id).joints
        lengths = bone_lengths(j)
        assert np.abs(lengths - lengths[0]).max() < 1e-9
        assert quality.floor_penetration(j) <= 0.01
        assert quality.knee_flexion_deg(j).max() <= 150
        assert quality.acceleration_violations(j) == {}
