import torch

from model.core.denoiser import MotionDenoiser
from model.nav.network import build_nav_model, nav_condition, start_goal_known, uses_floor_map
from model.nav.scene import ControlNetDenoiser, SingleSceneDenoiser
from model.stages.registry import needs_base_checkpoint


def test_start_and_goal_sit_on_first_and_last_valid_frame():
    start, goal = torch.ones(2, 5), 2 * torch.ones(2, 5)
    known, mask = start_goal_known(start, goal, torch.tensor([3, 5]), 6)
    assert mask.sum(dim=(1, 2)).tolist() == [10.0, 10.0]
    assert torch.equal(known[0, 2], goal[0]) and torch.equal(known[1, 4], goal[1])
    assert torch.equal(known[:, 0], start) and mask[0, 3:].sum() == 0


def test_condition_from_batch():
    batch = {"start": torch.zeros(1, 5), "goal": torch.ones(1, 5), "length": torch.tensor([4]),
             "valid": torch.ones(1, 4, dtype=torch.bool), "floor_map": torch.zeros(1, 1, 8, 8)}
    cond = nav_condition(batch, torch.zeros(1, 384))
    assert set(cond) == {"text", "known", "known_mask", "valid", "floor_map"}


def test_variants(make_config):
    mean, std = torch.zeros(5), torch.ones(5)
    base_cfg = make_config("nav-base")
    assert type(build_nav_model(base_cfg, mean, std)) is MotionDenoiser
    assert not uses_floor_map(base_cfg) and not needs_base_checkpoint(base_cfg)
    control = build_nav_model(make_config("nav-scene", "controlnet"), mean, std)
    assert isinstance(control, ControlNetDenoiser)
    assert not any(p.requires_grad for p in control.base.parameters())
    assert all(p.requires_grad for p in control.control.branch_layers.parameters())
    one_stage_cfg = make_config("nav-scene", "controlnet")
    one_stage_cfg.scene.one_stage = True
    assert all(p.requires_grad for p in build_nav_model(one_stage_cfg, mean, std).parameters())
    assert not needs_base_checkpoint(one_stage_cfg)
    assert isinstance(build_nav_model(make_config("nav-scene", "single"), mean, std), SingleSceneDenoiser)
    assert type(build_nav_model(make_config("nav-scene", "none"), mean, std)) is MotionDenoiser
