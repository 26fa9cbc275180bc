import numpy as np
import torch
import trimesh

from model.body.guidance import (
    FEET,
    chair_sdf,
    feet_on_floor_objective,
    furniture_penetration_objective,
    interaction_goal_objective,
    penetration_objective,
)
from model.body.lift import lifting_known
from model.core.config import FloorCropConfig
from model.core.diffusion import objective_guidance
from model.core.guidance import GuidanceTerm, x0_descent, x0_guidance
from model.nav.guidance import floor_collision_objective, nav_goal_objective
from motion.features import RIC
from motion.root import INTERACTION_DIM, ROOT_DIM
from sampaug.sdf import MeshSDFBatch


def _descends(objective, x: torch.Tensor, step: float = 1e-2) -> tuple[float, float]:
    """The objective before and after one gradient step on x."""
    x = x.clone().requires_grad_(True)
    before = objective(x).sum()
    grad, = torch.autograd.grad(before, x)
    return float(before.detach()), float(objective(x - step * grad).sum().detach())


def test_nav_goal_gradient_moves_the_last_frame_towards_the_goal():
    root = torch.zeros(1, 10, 5)
    root[..., 3] = 1.0
    goal = torch.tensor([[2.0, 0.9, 1.0, 1.0, 0.0]])
    x = root.clone().requires_grad_(True)
    grad, = torch.autograd.grad(nav_goal_objective(goal, torch.tensor([7]))(x).sum(), x)
    assert grad[0, 6, 0] < 0 and grad[0, 6, 2] < 0  # descent increases x and z
    assert torch.count_nonzero(grad[0, 7:]) == 0 and torch.count_nonzero(grad[0, :6]) == 0


def test_interaction_goal_gradient_points_at_the_goal():
    vector = torch.zeros(1, 4, INTERACTION_DIM)
    goal = torch.tensor([[0.5, 0.6, 1.0, 0.0, 1.0]])
    before, after = _descends(interaction_goal_objective(goal, torch.tensor([4])), vector)
    assert after < before


def test_collision_gradient_pushes_the_pelvis_back_onto_the_floor():
    crop = FloorCropConfig(size=20, resolution=0.1, center_x=0.0, center_z=0.0)
    walkable = torch.ones(20, 20)
    walkable[:, 12:] = 0.0  # blocked for x > 0.2
    from model.nav.floormap import outside_distance

    distance = outside_distance(walkable, 0.1)[None, None]
    root = torch.zeros(1, 3, 5)
    root[0, :, 0] = torch.tensor([0.0, 0.5, 0.6])
    objective = floor_collision_objective(distance, torch.ones(1, 3, dtype=torch.bool), crop)
    x = root.clone().requires_grad_(True)
    value = objective(x)
    grad, = torch.autograd.grad(value.sum(), x)
    assert value.item() > 0.2
    assert grad[0, 0, 0] == 0 and grad[0, 1, 0] > 0 and grad[0, 2, 0] > 0  # descent lowers x


def test_penetration_gradient_lifts_a_body_out_of_a_box():
    box = trimesh.creation.box((1.0, 0.5, 1.0))
    box.apply_translation([0.0, 0.25, 0.0])  # a 0.5 m block on the floor
    sdf = chair_sdf([box], resolution=24)
    vector = _standing_body()
    objective = penetration_objective(sdf, torch.eye(4)[None], torch.ones(1, 3, dtype=torch.bool))
    x = vector.clone().requires_grad_(True)
    value = objective(x)
    grad, = torch.autograd.grad(value.sum(), x)
    assert value.item() > 0
    assert grad[0, :, 1].sum() < 0  # descent raises the pelvis
    before, after = _descends(objective, vector, 0.5)
    assert after < before


def test_the_penetration_descent_pulls_the_limbs_out_of_an_exact_box_and_leaves_the_pelvis():
    box = trimesh.creation.box((1.0, 0.5, 1.0))
    box.apply_translation([0.0, 0.25, 0.0])  # a 0.5 m block on the floor; the legs stand in it
    vector = _standing_body()
    objective = penetration_objective(MeshSDFBatch.from_meshes([box]), torch.eye(4)[None],
                                      torch.ones(1, 3, dtype=torch.bool))
    mean, std = torch.zeros(INTERACTION_DIM), torch.full((INTERACTION_DIM,), 0.5)
    descent = x0_descent([GuidanceTerm(0.01, objective, through_network=False)], mean, std,
                         slice(ROOT_DIM, INTERACTION_DIM))
    x0 = vector / std
    stepped = descent(x0, torch.tensor([0])) * std
    assert objective(stepped).item() < objective(vector).item()
    torch.testing.assert_close(stepped[..., :ROOT_DIM], vector[..., :ROOT_DIM])


def test_penetration_in_a_scaled_model_space_is_measured_in_metres_beyond_the_margin():
    box = trimesh.creation.box((1.0, 0.5, 1.0))
    box.apply_translation([0.0, 0.25, 0.0])
    vector = _standing_body()
    valid = torch.ones(1, 3, dtype=torch.bool)
    world = penetration_objective(chair_sdf([box], resolution=32), torch.eye(4)[None], valid)(vector)
    # The same box as a model half its size, placed by a scale of 2.
    small = box.copy().apply_scale(0.5)
    to_model = torch.diag(torch.tensor([0.5, 0.5, 0.5, 1.0]))[None]
    scaled = penetration_objective(chair_sdf([small], resolution=32), to_model, valid, torch.tensor([2.0]))(vector)
    torch.testing.assert_close(scaled, world, rtol=0.05, atol=1e-3)
    margins = [float(penetration_objective(chair_sdf([box], resolution=32), torch.eye(4)[None], valid, margin=m)(vector))
               for m in (0.0, 0.05, 0.5)]
    assert margins[0] > margins[1] > margins[2] == 0.0  # the legs are less than 0.5 m deep


def test_the_furniture_penetration_sums_every_mesh_a_body_enters_and_ignores_the_far_ones():
    block = trimesh.creation.box((1.0, 0.5, 1.0))
    block.apply_translation([0.0, 0.25, 0.0])  # the legs stand in it
    far = trimesh.creation.box((0.5, 2.0, 0.5))
    far.apply_translation([3.0, 1.0, 0.0])
    vector = _standing_body()
    valid = torch.ones(1, 3, dtype=torch.bool)
    alone = penetration_objective(MeshSDFBatch.from_meshes([block]), torch.eye(4)[None], valid, margin=0.01)(vector)
    room = furniture_penetration_objective(MeshSDFBatch.from_meshes([block, far]), torch.eye(4)[None], valid, 0.01)
    torch.testing.assert_close(room(vector), alone)
    assert float(furniture_penetration_objective(MeshSDFBatch.from_meshes([far]), torch.eye(4)[None], valid)(vector)) == 0
    twice = furniture_penetration_objective(MeshSDFBatch.from_meshes([block, block]), torch.eye(4)[None], valid, 0.01)
    torch.testing.assert_close(twice(vector), 2 * alone)
    before, after = _descends(room, vector, 0.5)
    assert after < before


def _standing_body() -> torch.Tensor:
    """(1, 3, 268) a standing body, its pelvis still at 0.6 m above the floor."""
    known, _ = lifting_known(np.array([[0.0, 0.6, 0.0, 1.0, 0.0]] * 3, np.float32))
    vector = torch.from_numpy(known)[None]
    vector[..., ROOT_DIM + RIC.start: ROOT_DIM + RIC.stop] = torch.from_numpy(
        np.tile(_standing_ric(), (3, 1)).astype(np.float32))
    return vector


def _standing_ric() -> np.ndarray:
    from motion.skeleton import target_skeleton_positions

    joints = target_skeleton_positions()
    ric = joints[1:] - joints[0] * [1, 0, 1]
    ric[:, 1] += 0.6 - joints[0, 1]
    return ric.reshape(1, -1)


def test_x0_guidance_weights_terms_and_skips_zero_weights():
    mean, std = torch.zeros(2), torch.ones(2)
    assert x0_guidance([GuidanceTerm(0.0, lambda x: x.sum((1, 2)))], mean, std) is None
    hook = x0_guidance([GuidanceTerm(2.0, lambda x: (x ** 2).sum((1, 2)))], mean, std)
    reference = objective_guidance(lambda x: 2.0 * (x ** 2).sum((1, 2)), 1.0)
    xt = torch.randn(1, 3, 2, requires_grad=True)
    t = torch.tensor([5])
    assert torch.allclose(hook(xt * 2.0, xt, t), reference(xt * 2.0, xt, t))


def test_direct_terms_step_x0_in_metres_on_their_channels_at_every_step():
    mean, std = torch.zeros(3), torch.tensor([1.0, 2.0, 4.0])
    square = lambda x: (x ** 2).sum((1, 2))  # noqa: E731 - gradient 2 x in metres
    terms = [GuidanceTerm(1000.0, square), GuidanceTerm(0.1, square, through_network=False)]
    descent = x0_descent(terms, mean, std, slice(1, 3))
    x0 = torch.ones(1, 2, 3)  # normalised: the motion is std in metres
    for step in (5, 0):  # the final step too
        stepped = descent(x0, torch.tensor([step])) * std
        # 0.1 * grad = 0.2 * motion, on channels 1 and 2 only
        torch.testing.assert_close(stepped, torch.tensor([[[1.0, 1.6, 3.2]] * 2]))
    assert x0_descent(terms[:1], mean, std) is None
    # The through-network term alone makes the hook; the direct one does not enter it.
    xt = torch.randn(1, 2, 3, requires_grad=True)
    hook, reference = x0_guidance(terms, mean, std), x0_guidance(terms[:1], mean, std)
    torch.testing.assert_close(hook(0.5 * xt, xt, torch.tensor([5])), reference(0.5 * xt, xt, torch.tensor([5])))
    assert x0_guidance(terms[1:], mean, std) is None


def test_the_feet_objective_brings_a_raised_foot_down_at_the_end_and_leaves_planted_feet():
    from model.body.joints import interaction_to_joints

    vector = _standing_body()  # (1, 3, 268): feet near the floor, pelvis at 0.6 m
    lengths = torch.tensor([3])
    objective = feet_on_floor_objective(lengths, frames=2)
    planted = float(objective(vector))
    raised = vector.clone()
    right_foot = ROOT_DIM + RIC.start + 3 * (11 - 1) + 1  # the right toe's height (RIC holds joints 1..21)
    raised[:, :, right_foot] += 0.8  # the fixture's feet are 0.3 m below its floor
    assert float(objective(raised)) > planted + 0.3
    mean, std = torch.zeros(INTERACTION_DIM), torch.ones(INTERACTION_DIM)
    descent = x0_descent([GuidanceTerm(0.5, objective, through_network=False)], mean, std,
                         slice(ROOT_DIM, INTERACTION_DIM))
    stepped = descent(raised, torch.tensor([0]))
    torch.testing.assert_close(stepped[..., :ROOT_DIM], raised[..., :ROOT_DIM])  # the pelvis stays
    assert float(objective(stepped)) < float(objective(raised))
    heights = interaction_to_joints(stepped)[0, :, FEET, 1]
    assert float(heights[1:, 3].max()) < float(interaction_to_joints(raised)[0, 1:, 11, 1].min())  # the last 2 frames
    # Only the last `frames` frames count: a foot raised on the first frame costs nothing.
    early = vector.clone()
    early[:, 0, right_foot] += 0.8
    assert float(objective(early)) == planted
