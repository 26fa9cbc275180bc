import pytest
import torch

from model.body.known_blend import blend_known, blend_weights, known_blend_correction


def _start_and_goal(frames: int = 30, dim: int = 3) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    known = torch.zeros(1, frames, dim)
    mask = torch.zeros_like(known)
    mask[:, 0] = 1.0  # the whole start frame
    mask[:, -1, 0] = 1.0  # one goal channel
    known[:, -1, 0] = 2.0
    return known, mask, torch.ones(1, frames, dtype=torch.bool)


def test_blend_weights_fade_from_one_to_zero():
    w = blend_weights(5)
    assert w.shape == (9,) and float(w[4]) == 1.0
    assert torch.all(w[:4].diff() > 0) and float(w[0]) < 0.1
    torch.testing.assert_close(w, w.flip(0))


def test_a_missed_start_and_goal_shift_their_neighbours_and_nothing_far_away():
    known, mask, valid = _start_and_goal()
    x0 = torch.full((1, 30, 3), 0.5)  # misses the start by 0.5 and the goal channel by -1.5
    out = blend_known(x0, known, mask, valid, frames=6)
    torch.testing.assert_close(out[0, 0], torch.zeros(3))  # the known frame is met
    torch.testing.assert_close(out[0, -1, 0], torch.tensor(2.0))
    assert 0.0 < float(out[0, 1, 1]) < 0.5 and float(out[0, 1, 1]) < float(out[0, 3, 1])  # a fade, not a jump
    torch.testing.assert_close(out[0, 10:20], x0[0, 10:20])  # beyond the fade: unchanged
    torch.testing.assert_close(out[0, -2, 1:], x0[0, -2, 1:])  # the goal's free channels: unchanged
    # The step into the first free frame is the model's own step, not the 0.5 miss.
    assert float((out[0, 1] - out[0, 0]).abs().max()) < 0.2


def test_dense_known_values_shift_by_their_local_mean_miss_and_padding_is_kept():
    known = torch.zeros(1, 12, 1)
    mask = torch.ones_like(known)
    x0 = torch.full((1, 12, 1), 0.3)
    valid = torch.arange(12)[None] < 10
    out = blend_known(x0, known, mask, valid, frames=4)
    torch.testing.assert_close(out[0, :10], torch.zeros(10, 1), atol=1e-6, rtol=0)
    torch.testing.assert_close(out[0, 10:], x0[0, 10:])


def test_the_correction_is_the_blend_and_frames_must_be_positive():
    known, mask, valid = _start_and_goal()
    x0 = torch.randn(1, 30, 3)
    correction = known_blend_correction(known, mask, valid, 5)
    torch.testing.assert_close(correction(x0, torch.tensor([7])), blend_known(x0, known, mask, valid, 5))
    with pytest.raises(ValueError, match="blend frames"):
        blend_known(x0, known, mask, valid, 0)
