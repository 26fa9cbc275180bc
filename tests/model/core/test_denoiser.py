import pytest
import torch

from model.core.config import DenoiserConfig
from model.core.denoiser import KNOWN_ANCHOR, PREFIX_TOKENS, MotionDenoiser, impose, known_anchor, token_mean
from model.core.diffusion import TEXT_DROPPED, GaussianDiffusion


def _cond(batch: int, frames: int, lengths: list[int], dim: int = 5) -> dict:
    known = torch.randn(batch, frames, dim)
    mask = torch.zeros_like(known)
    mask[:, 0] = 1
    valid = torch.arange(frames)[None] < torch.tensor(lengths)[:, None]
    return {"text": torch.randn(batch, 16), "known": known, "known_mask": mask, "valid": valid}


def _net(known_relative: bool = False, frames_per_token: int = 1) -> MotionDenoiser:
    torch.manual_seed(0)
    return MotionDenoiser(DenoiserConfig(latent_dim=32, num_layers=2, num_heads=4, ff_dim=64, text_dim=16,
                                         known_relative=known_relative, frames_per_token=frames_per_token)).eval()


@pytest.mark.parametrize("known_relative,frames_per_token", [(False, 1), (True, 1), (False, 4), (True, 3)])
def test_output_shape_and_padding_does_not_leak(known_relative, frames_per_token):
    net = _net(known_relative, frames_per_token)
    cond = _cond(2, 10, [5, 10])
    xt = torch.randn(2, 10, 5)
    t = torch.tensor([3, 700])
    out = net(xt, t, cond)
    assert out.shape == (2, 10, 5)
    xt_changed = xt.clone()
    xt_changed[0, 5:] = 50.0  # only padding of sample 0
    torch.testing.assert_close(net(xt_changed, t, cond)[0, :5], out[0, :5], atol=1e-5, rtol=0)
    # Padded to more frames (as sampling pads to max_frames), the valid frames are unchanged.
    longer = {**cond, "known": torch.cat([cond["known"], torch.zeros(2, 6, 5)], dim=1),
              "known_mask": torch.cat([cond["known_mask"], torch.zeros(2, 6, 5)], dim=1),
              "valid": torch.arange(16)[None] < torch.tensor([[5], [10]])}
    padded = net(torch.cat([xt, torch.randn(2, 6, 5)], dim=1), t, longer)
    torch.testing.assert_close(padded[0, :5], out[0, :5], atol=1e-5, rtol=0)
    torch.testing.assert_close(padded[1, :10], out[1, :10], atol=1e-5, rtol=0)


def test_tokens_of_several_frames_give_a_piecewise_linear_output_between_token_centres():
    net = _net(True, 4)
    cond = _cond(1, 24, [24])
    with torch.no_grad():
        out = net(torch.randn(1, 24, 5), torch.tensor([400]), cond) - known_anchor(cond)[0]
    second = out.diff(n=2, dim=1)[0].abs().amax(dim=-1)
    # Token centres at frames 1.5, 5.5, ...: the offset bends only between frames 4j+1 and 4j+2.
    bends = torch.zeros(22, dtype=torch.bool)
    bends[torch.arange(0, 22, 4)] = True
    bends |= bends.roll(1)
    assert float(second[~bends].max()) < 1e-5 < float(second[bends].max())
    # One value per token: the transformer runs on ceil(24 / 4) = 6 frame tokens.
    tokens, padding, _ = net.embedding(torch.randn(1, 24, 5), torch.tensor([400]), cond)
    assert tokens.shape[1] == PREFIX_TOKENS + 6 and padding.shape == (1, PREFIX_TOKENS + 6)


@pytest.mark.parametrize("known_relative", [False, True])
def test_known_frames_replace_the_noisy_input(known_relative):
    cond = _cond(1, 4, [4])
    xt = torch.randn(1, 4, 5)
    x = impose(xt, cond)
    assert torch.equal(x[:, 0], cond["known"][:, 0]) and torch.equal(x[:, 1:], xt[:, 1:])
    net = _net(known_relative)
    other = xt.clone()
    other[:, 0] += 10.0  # the known frame's noisy value is overwritten, so it cannot matter
    t = torch.tensor([5])
    torch.testing.assert_close(net(other, t, cond), net(xt, t, cond))


def test_dropped_text_uses_the_null_embedding():
    net = _net()
    cond = _cond(2, 5, [5, 5])
    xt, t = torch.randn(2, 5, 5), torch.tensor([9, 9])
    dropped = {**cond, TEXT_DROPPED: torch.tensor([True, True])}
    other_text = {**dropped, "text": torch.randn(2, 16)}
    torch.testing.assert_close(net(xt, t, dropped), net(xt, t, other_text))
    assert not torch.allclose(net(xt, t, cond), net(xt, t, dropped))


def test_known_anchor_interpolates_between_known_frames_and_counts_gaps():
    known, mask = torch.zeros(2, 6, 2), torch.zeros(2, 6, 2)
    known[0, 0], known[0, 4] = torch.tensor([1.0, -1.0]), torch.tensor([5.0, 3.0])
    mask[0, 0], mask[0, 4] = 1, 1
    known[1, 2, 0], mask[1, 2, 0] = 3.0, 1  # one feature known at one frame, the other never
    anchor, gaps = known_anchor({"known": known, "known_mask": mask})
    torch.testing.assert_close(anchor[0, :, 0], torch.tensor([1.0, 2.0, 3.0, 4.0, 5.0, 5.0]))
    torch.testing.assert_close(anchor[0, :, 1], torch.tensor([-1.0, 0.0, 1.0, 2.0, 3.0, 3.0]))
    torch.testing.assert_close(anchor[1], torch.tensor([[3.0, 0.0]] * 6))
    torch.testing.assert_close(gaps[0], torch.tensor([[0, 0], [1, 3], [2, 2], [3, 1], [0, 0], [1, 6]]).float())
    torch.testing.assert_close(gaps[1], torch.tensor([[6, 2], [6, 1], [0, 0], [1, 6], [2, 6], [3, 6]]).float())


def test_known_relative_head_predicts_the_offset_from_the_start_goal_interpolation():
    net = _net(known_relative=True)
    torch.nn.init.zeros_(net.head.weight)
    torch.nn.init.zeros_(net.head.bias)
    cond = _cond(2, 7, [7, 5])
    lengths = torch.tensor([7, 5])
    cond["known_mask"][torch.arange(2), lengths - 1] = 1
    out = net(torch.randn(2, 7, 5), torch.tensor([10, 900]), cond)
    for i, length in enumerate(lengths.tolist()):
        start, goal = cond["known"][i, 0], cond["known"][i, length - 1]
        line = start + (goal - start) * (torch.arange(length)[:, None] / (length - 1))
        torch.testing.assert_close(out[i, :length], line)


def test_classifier_free_in_one_doubled_batch_equals_two_passes():
    from model.core.diffusion import classifier_free

    net = _net(True, 4)
    cond = _cond(2, 10, [6, 10])
    xt, t = torch.randn(2, 10, 5), torch.tensor([3, 700])
    uncond = net(xt, t, {**cond, TEXT_DROPPED: torch.ones(2, dtype=torch.bool)})
    expected = uncond + 2.5 * (net(xt, t, cond) - uncond)
    torch.testing.assert_close(classifier_free(net, 2.5)(xt, t, cond), expected, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("known_relative", [False, True])
def test_prepare_precomputes_the_known_anchor_without_changing_the_output(known_relative):
    from model.core.diffusion import classifier_free

    net = _net(known_relative, 3)
    cond = _cond(2, 10, [6, 10])
    cond["known_mask"][:, -1] = 1
    prepared = net.prepare(cond)
    assert (KNOWN_ANCHOR in prepared) == known_relative
    xt, t = torch.randn(2, 10, 5), torch.tensor([3, 700])
    for denoiser in (net, classifier_free(net, 2.5)):  # the pair doubles the prepared tensors too
        torch.testing.assert_close(denoiser(xt, t, prepared), denoiser(xt, t, cond), atol=0, rtol=0)


def test_cubic_token_interpolation_keeps_constants_and_ramps_and_bends_less_than_linear():
    from model.core.denoiser import tokens_to_frames

    ones = torch.ones(1, 6, 2)
    torch.testing.assert_close(tokens_to_frames(ones, 4, 24, interpolation="cubic"), torch.ones(1, 24, 2))
    ramp = (4 * torch.arange(6.0) + 1.5)[None, :, None]  # values at the token centres
    inner = tokens_to_frames(ramp, 4, 24, interpolation="cubic")[0, 6:18, 0]
    torch.testing.assert_close(inner, torch.arange(6.0, 18.0))  # B-splines reproduce straight lines
    rough = torch.randn(1, 6, 3, generator=torch.Generator().manual_seed(0))
    bend = {kind: tokens_to_frames(rough, 4, 24, interpolation=kind).diff(n=2, dim=1).abs().mean()
            for kind in ("linear", "cubic")}
    assert bend["cubic"] < 0.7 * bend["linear"]
    with pytest.raises(ValueError, match="unknown token interpolation"):
        tokens_to_frames(rough, 4, 24, interpolation="spline")


def test_short_period_sinusoids_are_left_out_of_the_encoding():
    from model.core.denoiser import sinusoidal_encoding

    full, limited = sinusoidal_encoding(torch.arange(10.0), 16), sinusoidal_encoding(torch.arange(10.0), 16, 16.0)
    periods = 2 * torch.pi / torch.exp(torch.arange(0, 16, 2) * (-torch.log(torch.tensor(10000.0)) / 16))
    kept = (periods >= 16).repeat_interleave(2)
    assert torch.equal(limited[:, kept], full[:, kept]) and not limited[:, ~kept].any() and (~kept).any()


def test_token_mean_averages_each_tokens_valid_frames():
    frames = torch.arange(10, dtype=torch.float32).reshape(1, 5, 2)
    valid = torch.tensor([[True, True, True, True, False]])
    means = token_mean(frames, valid, 2)
    torch.testing.assert_close(means, torch.tensor([[[1.0, 2.0], [5.0, 6.0], [0.0, 0.0]]]))


def _skip_net(frames_per_token: int) -> MotionDenoiser:
    torch.manual_seed(0)
    cfg = DenoiserConfig(latent_dim=32, num_layers=2, num_heads=4, ff_dim=64, text_dim=16, known_relative=True,
                         frames_per_token=frames_per_token, xt_skip=True)
    return MotionDenoiser(cfg, alphas_cumprod=GaussianDiffusion.cosine(1000).alphas_cumprod).eval()


@pytest.mark.parametrize("frames_per_token", [1, 2])
def test_xt_skip_follows_the_noisy_input_at_low_noise_and_the_head_at_high_noise(frames_per_token):
    net = _skip_net(frames_per_token)
    cond = _cond(1, 12, [12])
    anchor = known_anchor(cond)[0]
    xt = torch.randn(1, 12, 5)
    free = 1 - cond["known_mask"]
    with torch.no_grad():
        low = net(xt, torch.tensor([0]), cond)
        high = net(xt, torch.tensor([999]), cond)
        changed = xt + 5.0 * free
        # At low noise the free values move with x_t (at frame resolution with one frame a token).
        moved = net(changed, torch.tensor([0]), cond) - low
        # At the last step (abar ~ 0) x_t no longer reaches the output but through the network.
        net.head.weight.zero_()
        net.head.bias.zero_()
        no_head_high = net(xt, torch.tensor([999]), cond)
    interior = slice(4, 9)  # away from the known first frame and the spline's held ends
    torch.testing.assert_close(moved[:, interior], 5.0 * free[:, interior], atol=0.05, rtol=0)
    torch.testing.assert_close(no_head_high, anchor, atol=1e-3, rtol=0)
    assert float((high - anchor).abs().max()) > 1e-2


def test_xt_skip_needs_the_schedule():
    with pytest.raises(ValueError, match="alphas_cumprod"):
        MotionDenoiser(DenoiserConfig(xt_skip=True))
