"""Procedural locomotion: determinism, skeleton validity and physical plausibility."""

import re
from functools import lru_cache

import numpy as np
import pytest

from motion import quality
from motion.mirror import mirror_caption, mirror_joints
from motion.seeding import item_rng
from motion.skeleton import LEFT_HIP, LEFT_SHOULDER, RIGHT_HIP, RIGHT_SHOULDER, bone_lengths
from motion.synth.locomotion import synthesize_locomotion
from motion.synth.routes import KINDS, MAX_FRAMES, MIN_FRAMES, PACES, sample_spec

SEED = 7


@lru_cache(maxsize=None)
def clip_of_kind(kind: str, nth: int = 0):
    """The `nth` clip id (in order c0, c1, ...) whose sampled kind is `kind`, synthesized."""
    found = 0
    for i in range(2000):
        if sample_spec(item_rng(SEED, f"c{i}")).kind == kind:
            if found == nth:
                return synthesize_locomotion(f"c{i}", SEED)
            found += 1
    raise AssertionError(f"no clip of kind {kind}")


def sample_clips():
    return [clip_of_kind(kind) for kind in KINDS] + [clip_of_kind("run", 1), clip_of_kind("turn", 1)]


def facing_yaw(joints: np.ndarray) -> np.ndarray:
    """Unwrapped facing yaw from hips and shoulders (HumanML3D's across vector)."""
    across = joints[:, RIGHT_HIP] - joints[:, LEFT_HIP] + joints[:, RIGHT_SHOULDER] - joints[:, LEFT_SHOULDER]
    forward = np.cross(np.array([0.0, 1.0, 0.0]), across)
    return np.unwrap(np.arctan2(forward[:, 0], forward[:, 2]))


def test_same_seed_same_bytes_and_order_independent():
    a = synthesize_locomotion("c3", SEED)
    synthesize_locomotion("c9", SEED)
    b = synthesize_locomotion("c3", SEED)
    assert a.joints.tobytes() == b.joints.tobytes()
    assert a.captions == b.captions
    assert not np.allclose(a.joints[:10], synthesize_locomotion("c3", SEED + 1).joints[:10])


def test_shapes_frame_count_and_canonical_start():
    for clip in sample_clips():
        t = len(clip.joints)
        assert MIN_FRAMES <= t <= MAX_FRAMES
        assert clip.joints.shape == (t, 22, 3) and clip.local_rotations.shape == (t, 22, 3, 3)
        np.testing.assert_allclose(clip.root_positions, clip.joints[:, 0])
        np.testing.assert_allclose(clip.joints[0, 0, [0, 2]], 0.0, atol=1e-9)
        assert abs(facing_yaw(clip.joints)[0]) < np.radians(12)
        assert clip.params["num_frames"] == t and len(clip.captions) >= 2


def test_rotations_are_orthonormal_and_bone_lengths_constant():
    for clip in sample_clips():
        r = clip.local_rotations
        np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape),
                                   atol=1e-9)
        lengths = bone_lengths(clip.joints)
        assert np.abs(lengths - lengths[0]).max() < 1e-9


@pytest.mark.parametrize("kind", list(KINDS))
def test_physical_plausibility(kind):
    clip = clip_of_kind(kind)
    j = clip.joints
    assert quality.foot_skating_ratio(j) < 0.02
    assert quality.floor_penetration(j) <= 0.01
    knees = quality.knee_flexion_deg(j)
    assert knees.min() >= 0.0 and knees.max() <= 150.0
    assert quality.acceleration_violations(j) == {}
    # The pelvis stays at walking height: no crouching to make a step reach.
    assert 0.70 < j[:, 0, 1].min() and j[:, 0, 1].max() < 0.95


def test_speeds_match_the_requested_pace():
    for kind in ("straight", "run", "backward", "sidestep"):
        for nth in range(2):
            clip = clip_of_kind(kind, nth)
            lo, hi = PACES[clip.params["pace"]]
            assert lo <= clip.params["speed"] <= hi
            # Net displacement over the last (up to) 3 s: the pelvis sway mostly averages out.
            window = min(60, len(clip.joints) - 1)
            moved = clip.joints[-1, 0, [0, 2]] - clip.joints[-1 - window, 0, [0, 2]]
            cruise = np.linalg.norm(moved) * 20 / window
            assert cruise == pytest.approx(clip.params["speed"], rel=0.2)


def test_walking_cadence_and_arm_swing_are_human():
    clip = clip_of_kind("straight")
    j = clip.joints
    toe_height = j[:, [10, 11], 1]
    lifts = np.sum(np.diff((toe_height > 0.05).astype(int), axis=0) == 1)
    cadence = lifts / (len(j) / 20)
    assert 1.4 <= cadence <= 2.3
    # Contralateral: the left wrist is ahead when the right ankle is ahead.
    forward = np.array([np.sin(facing_yaw(j)), np.zeros(len(j)), np.cos(facing_yaw(j))]).T
    legs = np.sum((j[:, 8] - j[:, 7]) * forward, axis=-1)
    arms = np.sum((j[:, 20] - j[:, 21]) * forward, axis=-1)
    assert np.corrcoef(legs, arms)[0, 1] > 0.6


DIRECTION_WORDS = {"left": {"left", "counterclockwise"}, "right": {"right", "clockwise"}}


def direction_words(caption: str) -> set[str]:
    return set(re.findall(r"[a-z]+", caption)) & {"left", "right", "clockwise", "counterclockwise"}


@pytest.mark.parametrize("kind", ["turn", "curve", "circle", "sidestep"])
def test_direction_words_describe_the_motion_and_survive_mirroring(kind):
    for nth in range(2):
        clip = clip_of_kind(kind, nth)
        direction = clip.params["direction"]
        other = "right" if direction == "left" else "left"
        for caption in clip.captions:
            assert direction_words(caption) and direction_words(caption) <= DIRECTION_WORDS[direction]
            assert direction_words(mirror_caption(caption)) <= DIRECTION_WORDS[other]
        if kind == "sidestep":
            moved = clip.joints[-1, 0, 0] - clip.joints[0, 0, 0]  # +x is the body's left
            assert np.sign(moved) == (1 if direction == "left" else -1)
            continue
        turned = facing_yaw(clip.joints)[-1] - facing_yaw(clip.joints)[0]
        assert np.sign(turned) == (1 if direction == "left" else -1)
        mirrored = facing_yaw(mirror_joints(clip.joints))
        assert np.sign(mirrored[-1] - mirrored[0]) == -np.sign(turned)


def test_circle_captions_name_the_rotation_sense():
    clip = clip_of_kind("circle")
    sense = "counterclockwise" if clip.params["direction"] == "left" else "clockwise"
    assert any(f" {sense}" in c for c in clip.captions)
    total = abs(facing_yaw(clip.joints)[-1])
    assert total > np.radians(180)


def test_walks_always_touch_the_floor_and_runs_fly():
    def airborne(clip):
        return np.mean(clip.joints[:, [7, 8, 10, 11], 1].min(axis=1) > 0.05)

    assert airborne(clip_of_kind("straight")) == 0.0 and airborne(clip_of_kind("stop_and_go")) == 0.0
    assert all(airborne(clip_of_kind("run", nth)) > 0.1 for nth in range(2))
