"""The join check of `generate`'s outputs."""

import numpy as np
import pytest

from motion.synth.locomotion import synthesize_locomotion
from pipelines.generation.outputs import join_check


def _walk() -> np.ndarray:
    return synthesize_locomotion("000001", 0).joints[:60].astype(np.float64)


def test_a_walk_that_goes_on_is_a_smooth_join():
    walk = _walk()
    assert join_check(walk, 30, walk[29])["smooth"]


def test_a_jump_spread_over_the_frames_after_the_join_is_not_smooth():
    walk = _walk()
    jumped = walk.copy()
    offsets = np.array([0.0, 0.5, 1.2, 1.6, 1.7])  # the pelvis 1.7 m further within 4 frames of the join
    jumped[29:34, :, 0] += offsets[:, None]
    jumped[34:, :, 0] += offsets[-1]
    report = join_check(jumped, 30, jumped[29])
    assert not report["smooth"]
    assert report["pelvis_step_max_m"] > 0.5 > report["pelvis_step_max_around_m"]
    assert report["joint_step_max_offset"] == 1  # the 0.7 m step 30 -> 31, the second from the join's frame 29


def test_a_start_from_rest_is_judged_by_the_motion_it_goes_on_to():
    walk = _walk()
    started = np.concatenate([np.repeat(walk[:1], 30, axis=0), walk[:30]])  # still, then walking
    assert join_check(started, 30, started[29])["smooth"]


def test_a_join_needs_frames_before_it():
    with pytest.raises(ValueError, match="no frames before"):
        join_check(_walk(), 1, _walk()[0])


def test_a_jump_at_the_end_of_a_crossfade_is_not_smooth_and_the_fade_itself_is():
    walk = _walk()
    jumped = walk.copy()
    jumped[45:, :, 0] += 0.5  # 15 frames after the join, at the end of a 15-frame overlap
    assert join_check(jumped, 30, jumped[29])["smooth"]  # the 5 frames after the join alone miss it
    report = join_check(jumped, 30, jumped[29], overlap=15)
    assert not report["smooth"] and report["overlap_frames"] == 15
    assert report["joint_step_max_offset"] == 15  # the step 44 -> 45, counted from the join's frame 29
    assert join_check(walk, 30, walk[29], overlap=15)["smooth"]
