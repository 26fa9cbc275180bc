import numpy as np
import torch

from model.body import interaction_to_joints
from motion.features import features_to_joints, joints_to_features
from motion.root import interaction_vector
from motion.synth.locomotion import synthesize_locomotion


def test_equals_the_numpy_recovery_on_a_turning_clip():
    features = joints_to_features(synthesize_locomotion("000007", 3).joints)
    vector = torch.from_numpy(interaction_vector(features)).double()
    ours = interaction_to_joints(vector).numpy()
    np.testing.assert_allclose(ours, features_to_joints(features), atol=1e-4)
    batched = interaction_to_joints(torch.stack([vector, vector]))
    assert batched.shape == (2, len(features), 22, 3)


def test_the_joints_follow_the_given_root_and_are_differentiable():
    features = joints_to_features(synthesize_locomotion("000003", 1).joints)
    vector = torch.from_numpy(interaction_vector(features)).double().requires_grad_(True)
    moved = vector.detach().clone()
    moved[:, [0, 2]] += torch.tensor([0.5, -0.25], dtype=torch.float64)
    shift = interaction_to_joints(moved) - interaction_to_joints(vector.detach())
    torch.testing.assert_close(shift[..., [0, 2]], torch.tensor([0.5, -0.25], dtype=torch.float64).expand_as(shift[..., [0, 2]]))
    interaction_to_joints(vector)[..., 1].sum().backward()
    assert vector.grad is not None and vector.grad[:, 1].abs().sum() > 0
