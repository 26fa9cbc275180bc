"""The output body: the dataset's skeleton in every frame, feet planted by the legs, its own
features."""

import numpy as np
import torch

from model.body.foot_planting import SWING_CLEARANCE_M, hold_planted
from model.body.joints import interaction_to_joints, pelvis_frame_agrees
from model.body.skeleton import (FOOT_STEP_MAX_M, PLANT_STIFFNESS, ease_hold_edges, settle_body, with_swing_clearance,
                                 within_foot_speed, within_hip_range, without_bone_spikes)
from motion.features import ROT6D
from motion.quality import foot_skating_ratio
from motion.root import ROOT_DIM
from motion.skeleton import (FOOT_JOINTS, LEFT_ANKLE, LEFT_FOOT, LEFT_HIP, bone_lengths, on_skeleton,
                             target_skeleton_positions)
from motion.synth.locomotion import synthesize_locomotion

LENGTHS = bone_lengths(target_skeleton_positions())


def _walk(frames: int = 80) -> np.ndarray:
    return synthesize_locomotion("000001", 0).joints[:frames].astype(np.float64)


def test_a_network_body_with_wrong_bones_and_sliding_feet_becomes_a_skeleton_that_stands():
    walk = _walk()
    rng = np.random.default_rng(0)
    stretched = walk + rng.normal(0.0, 0.02, walk.shape)  # bones off by centimetres in every frame
    stretched[..., [0, 2]] += np.linspace(0, 0.3, len(walk))[:, None, None] * (np.arange(22) != 0)[None, :, None]
    stretched[:, list(FOOT_JOINTS), 1] -= 0.03  # feet in the floor
    body, vectors = settle_body(stretched)
    ratio = bone_lengths(body)[:, 1:] / LENGTHS[1:]
    assert np.abs(ratio - 1).max() < 1e-5
    np.testing.assert_allclose(body[:, 0], stretched[:, 0], atol=1e-6)  # the pelvis stays
    assert body[:, list(FOOT_JOINTS), 1].min() > -1e-6
    assert foot_skating_ratio(body) < foot_skating_ratio(stretched)
    # The vectors are the body's: their joints are its joints.
    np.testing.assert_allclose(interaction_to_joints(torch.from_numpy(vectors)).numpy(), body, atol=2e-3)


def test_the_networks_rotations_stay_in_the_vectors_when_given_and_the_rest_is_the_bodys():
    walk = _walk()
    rotations = np.random.default_rng(1).normal(size=(len(walk), 126)).astype(np.float32)
    _, recomputed = settle_body(walk)
    body, kept = settle_body(walk, rotations=rotations)
    np.testing.assert_array_equal(kept[:, ROOT_DIM + ROT6D.start:ROOT_DIM + ROT6D.stop], rotations)
    others = np.ones(kept.shape[1], bool)
    others[ROOT_DIM + ROT6D.start:ROOT_DIM + ROT6D.stop] = False
    np.testing.assert_array_equal(kept[:, others], recomputed[:, others])
    np.testing.assert_allclose(interaction_to_joints(torch.from_numpy(kept)).numpy(), body, atol=2e-3)


def test_a_foot_the_leg_cannot_reach_is_released_not_reached_by_stretching():
    stand = np.repeat(_walk(1), 30, axis=0)
    moving = stand.copy()
    away = np.linspace(0.0, 1.0, 30)[:, None]  # the body slides a metre, the feet stay planted
    body_joints = [j for j in range(22) if j not in FOOT_JOINTS]
    moving[:, body_joints, 0] += away
    body, _ = settle_body(moving)
    reach = np.linalg.norm(body[:, LEFT_ANKLE] - body[:, LEFT_HIP], axis=-1)
    assert reach.max() <= LENGTHS[4] + LENGTHS[7] + 1e-6  # thigh + shin, never more
    assert np.abs(bone_lengths(body)[:, 1:] / LENGTHS[1:] - 1).max() < 1e-5
    assert abs(body[-1, LEFT_ANKLE, 0] - stand[-1, LEFT_ANKLE, 0]) > 0.1  # released: it follows


def test_an_imposed_frame_keeps_its_feet():
    walk = _walk(40)
    pinned = np.zeros(40, bool)
    pinned[0] = True
    drifting = walk.copy()
    drifting[1:, list(FOOT_JOINTS), 0] += 0.05  # the next frames' feet elsewhere
    body, _ = settle_body(drifting, pinned)
    np.testing.assert_allclose(body[0, list(FOOT_JOINTS)], walk[0, list(FOOT_JOINTS)], atol=1e-4)


def test_a_thigh_out_of_the_hip_range_is_turned_to_its_edge_and_an_imposed_frame_is_not():
    from motion.quality import implausible_frames

    walk = _walk(20)
    bent = walk.copy()
    hip = walk[:, [LEFT_HIP]]
    leg = [4, 7, 10]  # left knee, ankle, toe: the leg swung 100 degrees back about the hip's left axis
    across = walk[:, 2] - walk[:, 1]
    axis = across / np.linalg.norm(across, axis=-1, keepdims=True)
    angle = np.radians(-100.0)
    vectors = walk[:, leg] - hip
    along = (vectors * axis[:, None]).sum(-1, keepdims=True) * axis[:, None]
    bent[:, leg] = hip + along + np.cos(angle) * (vectors - along) + np.sin(angle) * np.cross(axis[:, None], vectors)
    bent[:, list(FOOT_JOINTS), 1] = np.maximum(bent[:, list(FOOT_JOINTS), 1], 0.0)
    assert implausible_frames(bent)["hip_range"].all()
    pinned = np.zeros(20, bool)
    pinned[0] = True
    body, _ = settle_body(bent, pinned)
    flags = implausible_frames(body)
    assert not flags["hip_range"][1:].any() and flags["hip_range"][0]  # the imposed pose is kept as it is
    assert np.abs(bone_lengths(body)[:, 1:] / LENGTHS[1:] - 1).max() < 1e-5
    np.testing.assert_allclose(body[:, [j for j in range(22) if j not in leg]],
                               settle_body(walk, pinned)[0][:, [j for j in range(22) if j not in leg]], atol=0.05)


def test_a_leg_turned_into_the_hip_range_under_a_low_pelvis_puts_its_foot_back_on_the_floor():
    from motion.quality import implausible_frames

    walk = _walk(20)
    low = walk.copy()
    low[..., 1] -= 0.4  # a crouched body: a straight leg in the hip range would reach under the floor
    hip = low[:, [LEFT_HIP]]
    leg = [4, 7, 10]  # left knee, ankle, toe: swung 100 degrees back about the hip's left axis
    across = low[:, 2] - low[:, 1]
    axis = across / np.linalg.norm(across, axis=-1, keepdims=True)
    vectors = low[:, leg] - hip
    along = (vectors * axis[:, None]).sum(-1, keepdims=True) * axis[:, None]
    angle = np.radians(-100.0)
    low[:, leg] = hip + along + np.cos(angle) * (vectors - along) + np.sin(angle) * np.cross(axis[:, None], vectors)
    others = [j for j in FOOT_JOINTS if j not in leg]
    low[:, others, 1] = np.maximum(low[:, others, 1], 0.0)
    assert implausible_frames(low)["hip_range"].all()
    body, _ = settle_body(low)
    flags = implausible_frames(body)
    assert not flags["hip_range"].any() and not flags["foot_below_floor"].any()
    assert body[:, list(FOOT_JOINTS), 1].min() > -1e-4
    assert np.abs(bone_lengths(body)[:, 1:] / LENGTHS[1:] - 1).max() < 1e-5


def test_the_feet_after_an_imposed_pose_start_from_its_feet_not_one_frame_away():
    walk = _walk(30)
    imposed = walk.copy()
    imposed[0, [LEFT_ANKLE, LEFT_FOOT], 0] += 0.4  # the imposed pose's left foot 0.4 m beside the network's next one
    imposed[0, 4, 0] += 0.2
    pinned = np.zeros(30, bool)
    pinned[0] = True
    body, _ = settle_body(on_skeleton(imposed), pinned)
    np.testing.assert_allclose(body[0], on_skeleton(imposed)[0], atol=1e-4)

    def foot_steps(motion):
        return np.linalg.norm(np.diff(motion[:, [LEFT_ANKLE, LEFT_FOOT]], axis=0), axis=-1).max(-1)

    steps, own = foot_steps(body), foot_steps(on_skeleton(walk))
    assert steps[0] < 0.1  # not the 0.4 m gap in one frame (the swinging foot's own step is 0.28)
    assert (steps - own).max() < 0.2  # the gap spread over frames: under half of it in any one
    assert steps.max() <= FOOT_STEP_MAX_M + 1e-6
    assert np.abs(bone_lengths(body)[:, 1:] / LENGTHS[1:] - 1).max() < 1e-5


def test_no_foot_joint_moves_faster_than_the_foot_speed_limit_and_a_slow_foot_is_unchanged():
    feet = torch.zeros(2, 40, 4, 3, dtype=torch.float64)
    feet[0, 20:, :, 0] = 1.2  # the feet 1.2 m further in one frame
    feet[1, :, :, 0] = torch.linspace(0.0, 0.8, 40)[:, None]  # 2 cm a frame
    valid = torch.ones(2, 40, dtype=torch.bool)
    valid[0, 35:] = False
    feet[0, 35:] = 9.0  # padding: neither limited nor pulling the rest
    limited = within_foot_speed(feet, valid)
    steps = limited[0, :35].diff(dim=0).norm(dim=-1)
    assert steps.max() <= FOOT_STEP_MAX_M + 1e-9
    np.testing.assert_allclose(limited[0, [0, 34]].numpy(), feet[0, [0, 34]].numpy())  # the ends are reached
    assert torch.equal(limited[0, 35:], feet[0, 35:]) and torch.equal(limited[1], feet[1])


def test_a_foot_the_network_slid_while_planted_is_eased_to_its_hold_not_put_there_in_one_frame():
    free = torch.zeros(1, 40, 1, 2, dtype=torch.float64)
    free[0, 10:30, 0, 0] = torch.linspace(0.0, 0.6, 20)  # slides 0.6 m while on the floor
    free[0, 30:, 0, 0] = 0.6 + 0.15 * torch.arange(1, 11)  # then swings on
    weights = torch.zeros(1, 39, 1, dtype=torch.float64)
    weights[0, 10:29] = 1.0  # planted over frames 10-29
    held = hold_planted(free, weights, PLANT_STIFFNESS)
    assert held[0, 10:30, 0, 0].std() < 0.01  # held nearly still, about the slide's mean
    jump = (held - free)[0, 9:11, 0, 0].abs().max()
    eased = ease_hold_edges(free, held, weights)
    np.testing.assert_allclose(eased[0, 10:30].numpy(), held[0, 10:30].numpy())
    extra = (eased - free)[0, :, 0, 0].diff().abs()  # the steps the hold adds to the foot's own
    assert jump > 0.25 and extra.max() < 0.25 * jump  # the hold's 0.3 m reached over the frames around it
    np.testing.assert_allclose(eased[0, :2].numpy(), free[0, :2].numpy())  # far from the hold: free


def test_a_bone_that_turns_away_for_two_frames_takes_the_direction_around_it_and_a_smooth_walk_is_unchanged():
    walk = on_skeleton(_walk(30))
    glitched = walk.copy()
    glitched[12:14, 3] = walk[12:14, 0] + [0.0, -0.1, 0.08]  # spine1 down and forward for two frames
    glitched = on_skeleton(glitched)  # its children follow, as the network's bone directions give them
    repaired = without_bone_spikes(glitched)
    assert np.abs(glitched[12:14] - walk[12:14]).max() > 0.2  # the upper body thrown with it
    assert np.abs(repaired[12:14] - walk[12:14]).max() < 0.05
    np.testing.assert_array_equal(without_bone_spikes(walk), walk)
    pinned = np.zeros(30, bool)
    pinned[12] = True
    np.testing.assert_array_equal(without_bone_spikes(glitched, pinned)[12], glitched[12])
    assert np.abs(bone_lengths(repaired)[:, 1:] / LENGTHS[1:] - 1).max() < 1e-6


def test_a_leg_is_not_swung_to_a_pelvis_frame_that_is_not_the_torsos():
    sitting = on_skeleton(_walk(1))[0].copy()
    tilted = sitting.copy()
    tilted[3] = sitting[0] + np.array([0.0, -0.13, 0.03])  # spine1 down: the pelvis frame upside down
    joints = torch.from_numpy(np.stack([sitting, tilted]))[None]
    assert pelvis_frame_agrees(joints).tolist() == [[True, False]]
    limited = within_hip_range(joints)
    torch.testing.assert_close(limited[0, 1], joints[0, 1])  # its thighs read out of range: left alone


def test_a_swinging_foot_is_raised_as_a_whole_to_the_clearance_and_a_standing_one_stays():
    feet = torch.zeros(1, 5, 4, 3)  # FOOT_JOINTS order: ankles 6 cm up, toes on the floor
    feet[..., :2, 1] = 0.06
    swing = torch.zeros(1, 4, 4)
    swing[0, 1, 0] = 1.0  # the left ankle swings over the step 1 -> 2
    raised = with_swing_clearance(feet, swing)
    lift = raised - feet
    for frame in (1, 2):  # both frames of the step; the toe goes with its ankle
        assert abs(float(lift[0, frame, 0, 1]) - SWING_CLEARANCE_M) < 1e-6
        assert abs(float(lift[0, frame, 2, 1]) - SWING_CLEARANCE_M) < 1e-6
    assert float(lift[0, [0, 3, 4]].abs().max()) == 0.0 and float(lift[0, :, [1, 3]].abs().max()) == 0.0
    assert float(lift[..., 0::2].abs().max()) == 0.0  # only upwards
    high = feet.clone()
    high[..., 1] += 0.2  # a foot already above the clearance is left as it is
    torch.testing.assert_close(with_swing_clearance(high, swing), high)
