import torch

from model.config import DenoiserConfig
from model.denoiser import MotionDenoiser, impose
from model.diffusion import TEXT_DROPPED


def _cond(batch: int, frames: int, lengths: list[int], dim: int = 5) -> dict:
    known = torch.randn(batch, frames, dim)
    mask = torch.zeros_like(known)
    mask[:, 0] = 1
    valid = torch.arange(frames)[None] < torch.tensor(lengths)[:, None]
    return {"text": torch.randn(batch, 16), "known": known, "known_mask": mask, "valid": valid}


def _net() -> MotionDenoiser:
    torch.manual_seed(0)
    return MotionDenoiser(DenoiserConfig(latent_dim=32, num_layers=2, num_heads=4, ff_dim=64, text_dim=16)).eval()


def test_output_shape_and_padding_does_not_leak():
    net = _net()
    cond = _cond(2, 10, [6, 10])
    xt = torch.randn(2, 10, 5)
    t = torch.tensor([3, 700])
    out = net(xt, t, cond)
    assert out.shape == (2, 10, 5)
    xt_changed = xt.clone()
    xt_changed[0, 6:] = 50.0  # only padding of sample 0
    torch.testing.assert_close(net(xt_changed, t, cond)[0, :6], out[0, :6], atol=1e-5, rtol=0)


def test_known_frames_replace_the_noisy_input():
    cond = _cond(1, 4, [4])
    xt = torch.randn(1, 4, 5)
    x = impose(xt, cond)
    assert torch.equal(x[:, 0], cond["known"][:, 0]) and torch.equal(x[:, 1:], xt[:, 1:])
    net = _net()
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
