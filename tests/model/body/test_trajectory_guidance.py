import numpy as np
import pytest
import torch

from model.body.joints import interaction_to_joints
from model.body.trajectory_guidance import trajectory_descent, trajectory_objective, translation_steps
from motion.features import joints_to_features
from motion.root import interaction_vector
from motion.synth.locomotion import synthesize_locomotion


def _walk() -> torch.Tensor:
    features = joints_to_features(synthesize_locomotion("000011", 1).joints)
    return torch.from_numpy(interaction_vector(features).astype(np.float32))[None]


def test_the_objective_is_the_mean_squared_pelvis_miss_over_the_valid_frames():
    vector = torch.zeros(1, 4, 268)
    target = torch.tensor([[[0.0, 0.0, 0.0], [3.0, 0.0, 4.0], [0.0, 1.0, 0.0], [9.0, 9.0, 9.0]]])
    valid = torch.tensor([[True, True, True, False]])
    assert float(trajectory_objective(target, valid)(vector)[0]) == pytest.approx((0 + 25 + 1) / 3)


def test_a_translation_step_moves_every_joint_of_a_frame_with_its_pelvis():
    vector = _walk()
    step = torch.randn(*vector.shape[:2], 3, generator=torch.Generator().manual_seed(0)) * 0.2
    moved = translation_steps(vector, step)
    np.testing.assert_allclose(interaction_to_joints(moved), interaction_to_joints(vector) + step[:, :, None],
                               atol=1e-5)
    assert torch.equal(moved[..., 3:5], vector[..., 3:5])  # the heading is kept


def test_the_descent_pulls_each_frame_by_two_w_over_n_of_its_miss_and_never_past_the_path():
    vector = _walk()
    frames = vector.shape[1]
    target = vector[..., :3] + torch.tensor([0.5, 0.1, -0.3])
    valid = torch.ones(1, frames, dtype=torch.bool)
    mean, std = torch.full((268,), 0.1), torch.full((268,), 2.0)
    x0 = (vector - mean) / std
    for weight, pulled in ((frames / 8, 0.25), (frames / 2, 1.0), (10.0 * frames, 1.0)):
        out = trajectory_descent(target, valid, weight, mean, std)(x0, torch.zeros(1)) * std + mean
        np.testing.assert_allclose(out[..., :3] - vector[..., :3], pulled * (target - vector[..., :3]), atol=1e-4)
