"""The crossfade of a motion into the one before it."""

import numpy as np
import pytest

from model.body.crossfade import crossfade, crossfade_weights
from motion.synth.locomotion import synthesize_locomotion


def test_the_weights_rise_from_the_shared_frame_to_the_new_motion():
    weights = crossfade_weights(20)
    assert weights[0] == 0.0 and weights[-1] == pytest.approx(1.0) and len(weights) == 21
    assert (np.diff(weights) > 0).all()
    assert weights[3] < 0.06  # the new motion's first steps weigh almost nothing


def test_a_lurch_at_the_start_of_the_new_motion_is_taken_on_slowly():
    walk = synthesize_locomotion("000001", 0).joints[:60].astype(np.float64)
    lead = walk[30:51]  # the walk's last 21 frames, the fade's 20
    lurching = walk[30:].copy()
    lurching[1:, :, 0] += 0.5  # the new motion jumps 0.5 m sideways after its first frame
    blended = crossfade(lead, lurching)
    np.testing.assert_array_equal(blended[0], lead[0])
    np.testing.assert_array_equal(blended[21:], lurching[21:])
    walk_steps = np.linalg.norm(np.diff(walk[30:], axis=0), axis=-1).max()
    steps = np.linalg.norm(np.diff(blended, axis=0), axis=-1).max()
    assert steps < walk_steps + 0.5 * np.pi / 40 + 1e-9  # the jump spread at the fade's steepest slope
    assert np.linalg.norm(np.diff(lurching, axis=0), axis=-1).max() > 0.5


def test_a_lead_longer_than_the_motion_or_of_one_frame_is_refused():
    walk = synthesize_locomotion("000001", 0).joints[:10]
    with pytest.raises(ValueError, match="cannot fade"):
        crossfade(walk, walk[:5])
    with pytest.raises(ValueError, match="cannot fade"):
        crossfade(walk[:1], walk)
    with pytest.raises(ValueError, match="at least 1 frame"):
        crossfade_weights(0)
