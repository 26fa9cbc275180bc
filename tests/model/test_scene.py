import torch

from model.config import FloorMapConfig
from model.denoiser import MotionDenoiser
from model.scene import ControlNetDenoiser, FloorMapEncoder, query_features


def _cond(batch: int, frames: int, size: int) -> dict:
    known = torch.randn(batch, frames, 5)
    mask = torch.zeros_like(known)
    mask[:, 0], mask[:, -1] = 1, 1
    return {"text": torch.randn(batch, 384), "known": known, "known_mask": mask,
            "valid": torch.ones(batch, frames, dtype=torch.bool),
            "floor_map": (torch.rand(batch, 1, size, size) > 0.5).float()}


def test_zero_initialised_branch_leaves_base_output_unchanged(make_config):
    cfg = make_config("nav-scene", "controlnet")
    torch.manual_seed(0)
    base = MotionDenoiser(cfg.denoiser).eval()
    model = ControlNetDenoiser(base, cfg.scene, cfg.floor_map, torch.zeros(5), torch.ones(5)).eval()
    cond = _cond(3, 12, cfg.floor_map.size)
    xt, t = torch.randn(3, 12, 5), torch.tensor([1, 50, 99])
    with torch.no_grad():
        assert torch.equal(model(xt, t, cond), base(xt, t, cond))
        # The branch starts as a copy of the base, so it is not trivially inert.
        torch.testing.assert_close(model.branch_layers[0].linear1.weight, base.layers[0].linear1.weight)
        for linear in model.zero_linears:
            linear.weight.normal_()
        assert not torch.allclose(model(xt, t, cond), base(xt, t, cond))


def test_feature_grid_resolution(make_config):
    cfg = make_config("nav-scene")
    cfg.scene.map_stride = 4
    grid = FloorMapEncoder(cfg.scene).eval()(torch.zeros(2, 1, 64, 64))
    assert grid.shape == (2, cfg.scene.map_channels, 16, 16)


def test_query_reads_the_cell_under_each_pelvis():
    cfg = FloorMapConfig(size=8, resolution=0.5)  # spans [-2, 2] m in x and z
    xs = (torch.arange(8) + 0.5) * 0.5 - 2.0
    grid = torch.stack([xs[None].expand(8, 8), xs[:, None].expand(8, 8)])[None]  # channel 0 = x, 1 = z
    xz = torch.tensor([[[0.25, -1.75], [1.25, 0.75], [-0.3, 0.1]]])
    torch.testing.assert_close(query_features(grid, xz, cfg)[0], xz[0])
