import numpy as np
import pytest
import torch

from model.body.foot_planting import (
    STRETCH,
    SWING_SPEED_M,
    foot_planting_correction,
    hold_planted,
    plant_feet,
    planted_weights,
    swing_weights,
    two_bone_ik,
)
from model.body.joints import interaction_to_joints
from motion.features import RIC
from motion.quality import foot_skating_ratio
from motion.root import INTERACTION_DIM, ROOT_DIM
from motion.skeleton import (
    FOOT_JOINTS,
    LEFT_ANKLE,
    LEFT_FOOT,
    LEFT_HIP,
    LEFT_KNEE,
    NUM_JOINTS,
    RIGHT_ANKLE,
    RIGHT_FOOT,
    RIGHT_HIP,
    RIGHT_KNEE,
)


def _gliding_body(frames: int = 8, speed: float = 0.03) -> torch.Tensor:
    """(1, frames, 268) a standing body whose pelvis moves along +z and whose feet, on the floor,
    glide with it (as a lifted body's feet do)."""
    local = np.zeros((NUM_JOINTS, 3))
    local[:, 1] = 1.2  # upper body
    for side, (hip, knee, ankle, toe) in ((1, (LEFT_HIP, LEFT_KNEE, LEFT_ANKLE, LEFT_FOOT)),
                                          (-1, (RIGHT_HIP, RIGHT_KNEE, RIGHT_ANKLE, RIGHT_FOOT))):
        local[hip] = [0.1 * side, 0.87, 0.0]
        local[knee] = [0.1 * side, 0.48, 0.03]
        local[ankle] = [0.1 * side, 0.03, 0.0]
        local[toe] = [0.1 * side, 0.01, 0.12]
    vector = np.zeros((frames, INTERACTION_DIM), np.float32)
    z = speed * np.arange(frames)
    vector[:, 1], vector[:, 2], vector[:, 4] = 0.95, z, 1.0  # pelvis height, z; heading 0 (sin 0, cos 1)
    vector[:, ROOT_DIM + RIC.start: ROOT_DIM + RIC.stop] = local[1:].ravel()
    return torch.from_numpy(vector)[None]


def test_planted_weights_follow_the_height_and_the_valid_steps():
    feet = torch.zeros(1, 3, 2, 3)
    feet[:, :, 1, 1] = 0.3  # the second foot joint is high
    valid = torch.tensor([[True, True, False]])
    weights = planted_weights(feet, valid)
    assert weights.shape == (1, 2, 2)
    assert float(weights[0, 0, 0]) > 0.99 and float(weights[0, 0, 1]) < 1e-6
    assert float(weights[0, 1].abs().max()) == 0.0  # the step into padding


def test_a_low_foot_that_moves_as_fast_as_a_swing_is_not_planted():
    feet = torch.zeros(1, 4, 3, 3)  # three low foot joints: still, slow, swinging
    feet[0, :, 1, 0] = 0.5 * SWING_SPEED_M[0] * torch.arange(4)
    feet[0, :, 2, 2] = 1.5 * SWING_SPEED_M[1] * torch.arange(4)
    valid = torch.ones(1, 4, dtype=torch.bool)
    swing = swing_weights(feet)
    assert float(swing[0, :, :2].abs().max()) == 0.0 and torch.all(swing[0, :, 2] == 1.0)
    weights = planted_weights(feet, valid)
    assert float(weights[0, :, :2].min()) > 0.99 and float(weights[0, :, 2].max()) == 0.0
    middle = feet.clone()
    middle[0, :, 0, 0] = 0.5 * sum(SWING_SPEED_M) * torch.arange(4)  # half-way up the ramp
    assert abs(float(swing_weights(middle)[0, 0, 0]) - 0.5) < 1e-6


def test_hold_planted_stops_a_planted_foot_and_leaves_a_free_one():
    positions = torch.zeros(1, 10, 2, 1)
    positions[0, :, 0, 0] = positions[0, :, 1, 0] = 0.03 * torch.arange(10)
    weights = torch.zeros(1, 9, 2)
    weights[..., 0] = 1.0
    held = hold_planted(positions, weights, stiffness=1000.0)
    assert float(held[0, :, 0, 0].diff().abs().max()) < 1e-3
    torch.testing.assert_close(float(held[0, :, 0, 0].mean()), float(positions[0, :, 0, 0].mean()), atol=1e-4, rtol=0)
    torch.testing.assert_close(held[0, :, 1], positions[0, :, 1])


def test_two_bone_ik_reaches_a_reachable_target_with_the_bone_lengths():
    hip, knee, ankle = torch.tensor([0.0, 0.9, 0.0]), torch.tensor([0.0, 0.5, 0.05]), torch.tensor([0.0, 0.1, 0.0])
    target = torch.tensor([0.0, 0.2, -0.2])
    new_knee, new_ankle = two_bone_ik(hip, knee, ankle, target)
    torch.testing.assert_close(new_ankle, target)
    torch.testing.assert_close((new_knee - hip).norm(), (knee - hip).norm())
    torch.testing.assert_close((new_ankle - new_knee).norm(), (ankle - knee).norm())
    assert float(new_knee[2]) > float(hip[2] + target[2]) / 2  # still bent forwards, in the leg's plane
    assert abs(float(new_knee[0])) < 1e-6


def test_two_bone_ik_stretches_a_short_leg_at_most_by_the_stretch():
    hip, knee, ankle = torch.tensor([0.0, 0.9, 0.0]), torch.tensor([0.0, 0.5, 0.05]), torch.tensor([0.0, 0.1, 0.0])
    target = torch.tensor([0.0, 0.0, -1.0])
    new_knee, new_ankle = two_bone_ik(hip, knee, ankle, target)
    leg = float((knee - hip).norm() + (ankle - knee).norm())
    reach = float((new_ankle - hip).norm())
    assert reach == pytest.approx(STRETCH * leg, rel=1e-4)
    direction = (target - hip) / (target - hip).norm()
    torch.testing.assert_close((new_ankle - hip) / reach, direction)


def test_plant_feet_stops_gliding_feet_and_keeps_the_pelvis_and_the_legs():
    vector = _gliding_body()
    valid = torch.ones(1, vector.shape[1], dtype=torch.bool)
    before = interaction_to_joints(vector)[0]
    planted = plant_feet(vector, valid, stiffness=1000.0)
    after = interaction_to_joints(planted)[0]
    assert foot_skating_ratio(before.numpy()) == 1.0
    assert foot_skating_ratio(after.numpy()) < 0.2
    torch.testing.assert_close(after[:, 0], before[:, 0])
    feet = list(FOOT_JOINTS)
    assert float(after[:, feet, 1].max()) < 0.05  # planted, not lifted
    for hip, knee, ankle in ((LEFT_HIP, LEFT_KNEE, LEFT_ANKLE), (RIGHT_HIP, RIGHT_KNEE, RIGHT_ANKLE)):
        leg = (before[:, knee] - before[:, hip]).norm(dim=-1) + (before[:, ankle] - before[:, knee]).norm(dim=-1)
        new = (after[:, knee] - after[:, hip]).norm(dim=-1) + (after[:, ankle] - after[:, knee]).norm(dim=-1)
        assert float((new / leg).max()) <= STRETCH + 1e-4
    changed = (planted != vector).any(dim=1)[0].nonzero().flatten().tolist()
    allowed = {ROOT_DIM + RIC.start + (j - 1) * 3 + k for j in (*feet, LEFT_KNEE, RIGHT_KNEE) for k in range(3)}
    assert changed and set(changed) <= allowed


def test_foot_planting_correction_keeps_the_known_values_and_plants_at_every_step():
    vector = _gliding_body()
    mean, std = torch.zeros(INTERACTION_DIM), torch.full((INTERACTION_DIM,), 2.0)
    x0 = vector / 2.0
    known_mask = torch.zeros_like(x0)
    known_mask[..., :ROOT_DIM] = 1.0
    known = x0 * known_mask
    valid = torch.ones(1, x0.shape[1], dtype=torch.bool)
    correction = foot_planting_correction(1000.0, known, known_mask, valid, mean, std)
    for step in (0, 10):
        corrected = correction(x0, torch.tensor([step]))
        torch.testing.assert_close(corrected[..., :ROOT_DIM], x0[..., :ROOT_DIM])
        assert foot_skating_ratio(interaction_to_joints(corrected * std)[0].numpy()) < 0.2


def test_a_known_first_pose_anchors_the_planted_feet_of_the_frames_after_it():
    vector = _gliding_body()
    mean, std = torch.zeros(INTERACTION_DIM), torch.ones(INTERACTION_DIM)
    first = vector[:, :1].clone()
    ankle = ROOT_DIM + RIC.start + (LEFT_ANKLE - 1) * 3
    first[..., ankle + 2] -= 0.4  # the known first pose has its left foot 0.4 m back
    known_mask = torch.zeros_like(vector)
    known_mask[..., :ROOT_DIM] = 1.0
    known_mask[:, 0] = 1.0  # the whole first frame is known (a motion the walk continues)
    known = vector * known_mask
    known[:, :1] = first
    valid = torch.ones(1, vector.shape[1], dtype=torch.bool)
    corrected = foot_planting_correction(1000.0, known, known_mask, valid, mean, std)(vector, torch.tensor([0]))
    imposed = torch.where(known_mask.bool(), known, corrected)  # what the sampler keeps
    joints = interaction_to_joints(imposed)[0]
    # Frame 1's planted left ankle starts where the known frame's is (0.05 m on; the leg then lifts
    # it as the pelvis walks on), not where its own stance was, 0.45 m away (before the anchors).
    assert float((joints[1, LEFT_ANKLE] - joints[0, LEFT_ANKLE])[[0, 2]].norm()) < 0.1
