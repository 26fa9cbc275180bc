import pytest
import torch

from model.core.config import FloorCropConfig
from model.core.denoiser import MotionDenoiser
from model.nav.floormap import outside_distance
from model.nav.scene import ControlNetDenoiser, FloorMapEncoder, floor_penetration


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
    model = ControlNetDenoiser(base, cfg.scene, cfg.floor_crop, torch.zeros(5), torch.ones(5)).eval()
    cond = _cond(3, 12, cfg.floor_crop.size)
    xt, t = torch.randn(3, 12, 5), torch.tensor([1, 50, 99])
    with torch.no_grad():
        assert torch.equal(model(xt, t, cond), base(xt, t, cond))
        # The branch starts as a copy of the base, so it is not trivially inert.
        torch.testing.assert_close(model.control.branch_layers[0].linear1.weight, base.layers[0].linear1.weight)
        for linear in model.control.zero_linears:
            linear.weight.normal_()
        assert not torch.allclose(model(xt, t, cond), base(xt, t, cond))


def test_feature_grid_resolution(make_config):
    cfg = make_config("nav-scene")
    cfg.scene.map_stride = 4
    grid = FloorMapEncoder(cfg.scene).eval()(torch.zeros(2, 1, 64, 64))
    assert grid.shape == (2, cfg.scene.map_channels, 16, 16)


def test_floor_penetration_measures_and_pushes_pelvis_back_to_the_floor():
    cfg = FloorCropConfig(size=20, resolution=0.1)  # [-1, 1] m; walkable where x < 0
    walkable = torch.zeros(20, 20)
    walkable[:, :10] = 1.0
    distance = outside_distance(walkable, cfg.resolution)[None, None]
    root = torch.zeros(1, 3, 5, requires_grad=True)
    with torch.no_grad():
        root[0, :, 0] = torch.tensor([-0.5, 0.55, 0.75])  # on the floor, 0.55 m and 0.75 m off it
        root[0, :, 2] = 0.3
    valid = torch.tensor([[True, True, False]])  # the last frame is padding
    loss = floor_penetration(distance, root, valid, cfg)
    assert float(loss.detach()) == pytest.approx(0.55 / 2, abs=1e-5)
    loss.backward()
    grad = root.grad[0]
    assert grad[0].abs().sum() == 0 and grad[2].abs().sum() == 0
    assert grad[1, 0] > 0 and grad[1, 1:].abs().sum() == 0  # descent moves x back towards the floor
