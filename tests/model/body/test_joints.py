import numpy as np
import pytest
import torch

from model.body.joints import foot_contact_loss, interaction_to_joints
from motion.features import FOOT_CONTACT, features_to_joints, joints_to_features
from motion.root import INTERACTION_DIM, ROOT_DIM, interaction_vector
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


def test_masks_of_each_kind():
    from model.body.joints import LIFTING_DIMS, MASK_KINDS, known_masks

    kinds = torch.tensor([MASK_KINDS.index(k) for k in MASK_KINDS])
    lengths = torch.tensor([5, 4, 6, 3])
    mask = known_masks(kinds, lengths, 6)
    interaction, lifting, start, none = mask
    assert interaction[0].all() and interaction[4, :5].all() and interaction[4, 5:].sum() == 0
    assert interaction[1:4].sum() == 0 and interaction[5].sum() == 0
    assert lifting[:4, :LIFTING_DIMS].all() and lifting[4:].sum() == 0 and lifting[:, LIFTING_DIMS:].sum() == 0
    assert start[0].all() and start[1:].sum() == 0
    assert none.sum() == 0


def test_drawn_kinds_follow_the_weights_and_the_condition_holds_the_batch_values():
    from model.body.joints import MASK_KINDS, body_condition, draw_kinds

    kinds = draw_kinds(4000, (1.0, 0.0, 3.0, 0.0), torch.Generator().manual_seed(0))
    assert set(kinds.tolist()) == {0, 2} and abs((kinds == 2).float().mean() - 0.75) < 0.03
    motion = torch.randn(2, 6, 268)
    batch = {"motion": motion, "length": torch.tensor([6, 4]), "valid": torch.ones(2, 6, dtype=torch.bool)}
    cond = body_condition(batch, torch.zeros(2, 8), torch.tensor([MASK_KINDS.index("interaction")] * 2))
    torch.testing.assert_close(cond["known"], motion * cond["known_mask"])
    assert cond["known_mask"][1, 3, :5].all() and not cond["known_mask"][1, 5].any()


def test_foot_contact_loss_counts_only_planted_labelled_steps_of_valid_frames():
    def moving(step: float) -> torch.Tensor:
        vector = torch.zeros(1, 4, INTERACTION_DIM)
        vector[..., 4] = 1.0  # cos: heading 0; every joint at the pelvis (ric 0)
        vector[0, :, 0] = step * torch.arange(4.0)
        return vector

    target = torch.zeros(1, 4, INTERACTION_DIM)
    contact = slice(ROOT_DIM + FOOT_CONTACT.start, ROOT_DIM + FOOT_CONTACT.stop)
    target[0, 0, contact] = 1.0  # all four foot joints planted over step 0 -> 1
    target[0, 2, contact] = 1.0  # step 2 -> 3 ends on padding: not counted
    valid = torch.tensor([[True, True, True, False]])
    assert float(foot_contact_loss(moving(0.0), target, valid)) == 0.0
    assert float(foot_contact_loss(moving(0.1), target, valid)) == pytest.approx(0.01)
    target[0, 0, contact] = 0.0  # a swinging foot may move
    assert float(foot_contact_loss(moving(0.1), target, valid)) == 0.0
    predicted = moving(0.1).requires_grad_(True)
    target[0, 1, contact] = 1.0
    foot_contact_loss(predicted, target, valid).backward()
    assert predicted.grad[0, :, 0].abs().sum() > 0


def test_proxy_points_equal_the_numpy_proxy_and_differentiate():
    from model.body.joints import proxy_points
    from motion.proxy import BodyProxy
    from motion.skeleton import target_skeleton_positions

    joints = np.stack([target_skeleton_positions(), target_skeleton_positions() + [0.3, 0.0, 0.1]])
    torch_joints = torch.tensor(joints, requires_grad=True)
    points = proxy_points(torch_joints)
    np.testing.assert_allclose(points.detach().numpy(), BodyProxy.default().pose(joints), atol=1e-9)
    points[..., 1].sum().backward()
    assert torch.isfinite(torch_joints.grad).all() and torch_joints.grad.abs().sum() > 0


def test_the_joint_losses_are_zero_on_the_target_and_see_what_each_measures():
    from model.body.joints import bone_length_loss, joint_position_loss, joint_velocity_loss
    from motion.root import interaction_vector
    from motion.features import joints_to_features
    from motion.synth.locomotion import synthesize_locomotion

    target = torch.from_numpy(interaction_vector(joints_to_features(synthesize_locomotion("000001", 0).joints)))[None]
    valid = torch.ones(1, target.shape[1], dtype=torch.bool)
    for loss in (joint_position_loss, joint_velocity_loss, bone_length_loss):
        assert float(loss(target, target, valid)) < 1e-10
    moved = target.clone()
    moved[..., 0] += 0.1  # the whole body 10 cm along x: the same pose, bones and steps
    assert max(float(loss(moved, target, valid)) for loss in (joint_position_loss, joint_velocity_loss,
                                                                bone_length_loss)) < 1e-10
    raised = target.clone()
    raised[..., 5 + 4: 5 + 67: 3] += 0.1  # every joint but the pelvis 10 cm along x (the ric channels)
    assert float(joint_position_loss(raised, target, valid)) == pytest.approx(0.01 * 21 / 22, rel=1e-3)
    stretched = target.clone()
    stretched[..., 5 + 4: 5 + 67] *= 1.1  # the root-relative positions 10 % further out: longer bones
    assert float(bone_length_loss(stretched, target, valid)) > 1e-4


def test_forward_kinematics_of_the_rotations_is_the_body_of_consistent_vectors():
    from model.body.joints import rotation_position_loss, rotations_to_joints
    from motion.features import ROT6D

    vector = torch.from_numpy(interaction_vector(joints_to_features(synthesize_locomotion("000001", 0).joints))).double()
    np.testing.assert_allclose(rotations_to_joints(vector).numpy(), interaction_to_joints(vector).numpy(), atol=1e-6)
    valid = torch.ones(1, len(vector), dtype=torch.bool)
    assert float(rotation_position_loss(vector[None], vector[None], valid)) < 1e-12
    turned = vector.clone()
    turned[:, ROOT_DIM + ROT6D.start: ROOT_DIM + ROT6D.start + 6] = torch.tensor([1.0, 0, 0, 0, 0, 1.0])  # left hip
    assert float(rotation_position_loss(turned[None], vector[None], valid)) > 1e-3


def _leg_turned(flexion_deg: float, abduction_deg: float) -> np.ndarray:
    """The target skeleton with its left leg (knee, ankle, toe rigidly) turned about the left hip
    in the body's own frame: forward by `flexion_deg`, then out to the left by `abduction_deg`."""
    from scipy.spatial.transform import Rotation

    from motion.skeleton import target_skeleton_positions

    pose = target_skeleton_positions().astype(np.float64).copy()
    left = pose[1] - pose[2]
    left /= np.linalg.norm(left)
    up = np.array([0.0, 1.0, 0.0])
    forward = np.cross(left, up)  # up x right, as `implausible_frames` has it

    def about(axis: np.ndarray, towards: np.ndarray, degrees: float) -> Rotation:
        # The turn about `axis` that takes straight down towards `towards` for positive degrees.
        turn = Rotation.from_rotvec(axis * np.radians(degrees))
        return turn if np.dot(turn.apply(-up), towards) * degrees >= 0 else turn.inv()

    turn = about(forward, left, abduction_deg) * about(left, forward, flexion_deg)
    pose[[4, 7, 10]] = pose[1] + turn.apply(pose[[4, 7, 10]] - pose[1])
    return pose


def test_hip_angles_and_the_pose_range_loss_agree_with_the_plausibility_check():
    from model.body.joints import RANGE_MARGIN_DEG, hip_angles, pose_range_loss
    from motion.features import joints_to_features
    from motion.quality import HIP_ABDUCTION_DEG, HIP_FLEXION_DEG, implausible_frames

    rest_flexion, rest_abduction = (np.degrees(float(a[0])) for a in hip_angles(torch.from_numpy(_leg_turned(0, 0))))
    grid = [(f, a) for f in range(-120, 181, 20) for a in range(-70, 101, 20)]
    for flexion, abduction in grid:
        pose = _leg_turned(flexion, abduction)
        left_flexion, left_abduction = (np.degrees(float(a[0])) for a in hip_angles(torch.from_numpy(pose)))
        if abs(abduction) < 5:  # in the sagittal plane the leg's flexion is the turn's
            assert (left_flexion - rest_flexion - flexion + 180) % 360 - 180 == pytest.approx(0, abs=1.0)
        if abs(flexion) < 5 and abs(abduction) <= 70:  # (the pelvis frame leans: at 90 it is 84)
            assert left_abduction - rest_abduction == pytest.approx(abduction, abs=1.5)
        within = (HIP_FLEXION_DEG[0] <= left_flexion <= HIP_FLEXION_DEG[1]
                  and HIP_ABDUCTION_DEG[0] <= left_abduction <= HIP_ABDUCTION_DEG[1])
        assert bool(implausible_frames(pose[None])["hip_range"][0]) == (not within), (flexion, abduction)
        lifted = pose + [0.0, 1.0, 0.0]  # no foot below the floor: only the hip range counts
        vector = torch.from_numpy(interaction_vector(joints_to_features(np.stack([lifted, lifted]))))[None]
        loss = float(pose_range_loss(vector, vector, torch.ones(1, 2, dtype=torch.bool)))
        inside = (HIP_FLEXION_DEG[0] + RANGE_MARGIN_DEG < left_flexion < HIP_FLEXION_DEG[1] - RANGE_MARGIN_DEG
                  and HIP_ABDUCTION_DEG[0] + RANGE_MARGIN_DEG < left_abduction < HIP_ABDUCTION_DEG[1] - RANGE_MARGIN_DEG)
        assert (loss < 1e-8) == inside, (flexion, abduction, loss)
    assert sum(not bool(implausible_frames(_leg_turned(*g)[None])["hip_range"][0]) for g in grid) > 20  # both kinds tried


def test_the_pose_range_loss_is_zero_on_the_dataset_s_walking_and_grows_with_a_foot_below_the_floor():
    from model.body.joints import pose_range_loss

    vector = torch.from_numpy(interaction_vector(joints_to_features(synthesize_locomotion("000001", 0).joints)))[None]
    valid = torch.ones(1, vector.shape[1], dtype=torch.bool)
    assert float(pose_range_loss(vector, vector, valid)) < 1e-10
    sunk = vector.clone().requires_grad_(True)
    down = torch.zeros_like(vector)
    down[..., 1] = -0.2
    down[..., ROOT_DIM + 4 + 1: ROOT_DIM + 4 + 63: 3] = -0.2  # the ric heights are absolute
    loss = pose_range_loss(sunk + down, vector, valid)  # the pelvis, and every joint with it, 20 cm down
    assert float(loss.detach()) > 0.1 ** 2 * 2  # each foot at least 10 cm under the floor
    loss.backward()
    assert float(sunk.grad[..., ROOT_DIM + 4 + 1: ROOT_DIM + 4 + 63: 3].sum()) < 0  # raising the feet lowers it
