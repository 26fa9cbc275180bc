"""Quality metrics on hand-made joint sequences."""

import numpy as np
import pytest

from motion import quality
from motion.skeleton import forward_kinematics, target_skeleton_positions


def standing(frames: int = 20) -> np.ndarray:
    pose = target_skeleton_positions() - [0, target_skeleton_positions()[:, 1].min(), 0]
    return np.repeat(pose[None], frames, axis=0)


def test_skating_counts_sliding_near_floor_feet_only():
    joints = standing()
    assert quality.foot_skating_ratio(joints) == 0.0
    sliding = joints.copy()
    sliding[10:, 10, 0] += np.arange(10) * 0.03  # left toe slides 3 cm per frame from frame 10
    assert quality.foot_skating_ratio(sliding) == pytest.approx(9 / 19)
    lifted = sliding.copy()
    lifted[:, 10, 1] += 0.1  # the same motion in the air is a swing, not a slide
    assert quality.foot_skating_ratio(lifted) == 0.0
    slow = joints.copy()
    slow[:, 10, 0] += np.arange(20) * 0.02  # below 2.5 cm per frame
    assert quality.foot_skating_ratio(slow) == 0.0


def test_floor_penetration_and_knee_flexion():
    joints = standing()
    assert quality.floor_penetration(joints) == 0.0
    joints[3, 11, 1] = -0.04
    assert quality.floor_penetration(joints) == pytest.approx(0.04)
    rot = np.tile(np.eye(3), (1, 22, 1, 1))
    c, s = np.cos(np.radians(60)), np.sin(np.radians(60))
    rot[0, 4] = [[1, 0, 0], [0, c, -s], [0, s, c]]  # left knee bent 60 degrees
    knees = quality.knee_flexion_deg(forward_kinematics(rot, np.zeros((1, 3))))
    np.testing.assert_allclose(knees[0], [60.0, 0.0], atol=1e-6)


def test_acceleration_limits_and_bone_lengths():
    joints = standing(10)
    assert quality.acceleration_violations(joints) == {}
    joints[5, 20, 1] += 0.3  # a wrist jumping 30 cm for one frame: 0.3 * 400 * 2 m/s^2
    assert set(quality.acceleration_violations(joints)) == {"left_wrist"}
    assert quality.bone_length_deviation(joints) > 0.1
    assert quality.bone_length_deviation(standing(4)) == 0.0
    assert quality.ACCELERATION_LIMITS.shape == (22,)
    np.testing.assert_allclose(quality.root_speed(standing(3)), 0.0)


def _standing(frames: int = 4) -> np.ndarray:
    from motion.features import features_to_joints, joints_to_features
    from motion.skeleton import target_skeleton_positions

    pose = np.repeat(target_skeleton_positions()[None], frames + 1, axis=0)
    return features_to_joints(joints_to_features(pose)).astype(np.float64)


def test_the_target_skeleton_and_its_mirror_are_on_the_skeleton_and_a_stretched_leg_is_not():
    from motion.mirror import mirror_joints
    from motion.quality import off_skeleton_frames

    stand = _standing()
    assert not off_skeleton_frames(stand).any() and not off_skeleton_frames(mirror_joints(stand)).any()
    stretched = stand.copy()
    stretched[2:, 7, 1] -= 0.02  # a shin 5 % longer from frame 2 on
    np.testing.assert_array_equal(off_skeleton_frames(stretched), [False, False, True, True])


def test_implausible_poses_are_flagged_and_a_standing_body_is_not():
    from motion.quality import implausible_frames

    stand = _standing()
    assert not implausible_frames(stand)["any"].any()
    cases = {}
    knee = stand.copy()
    knee[:, 4, 2] -= 0.12  # the left knee pushed behind the line from hip to ankle: the toes point +z
    cases["knee_backwards"] = knee
    floor = stand.copy()
    floor[:, 10, 1] = -0.05
    cases["foot_below_floor"] = floor
    torso = stand.copy()
    torso[:, 20] = (stand[:, 3] + stand[:, 6]) / 2  # a wrist in the belly
    cases["limb_in_torso"] = torso
    hip = stand.copy()
    hip[:, [4, 7, 10]] = stand[:, [1]] + (stand[:, [4, 7, 10]] - stand[:, [1]]) * [1, -1, -1]  # the leg up behind
    cases["hip_range"] = hip
    for check, pose in cases.items():
        flags = implausible_frames(pose)
        assert flags[check].all() and flags["any"].all(), check
    thrown = stand.copy()
    thrown[2, 21] += [0.6, 0.0, 0.0]  # a wrist 0.6 m away for one frame (12 m/s each way at 20 fps)
    np.testing.assert_array_equal(implausible_frames(thrown)["joint_jump"], [False, False, True, True])
    assert implausible_frames(thrown, fps=30.0)["joint_jump"].any()  # 18 m/s: still too fast
    assert not implausible_frames(thrown, fps=10.0)["joint_jump"].any()  # 6 m/s at 10 fps: a fast arm


def test_a_body_s_features_agree_and_a_network_s_need_not():
    from motion.features import ROT6D, joints_to_features
    from motion.quality import feature_consistency
    from motion.synth.locomotion import synthesize_locomotion

    features = joints_to_features(synthesize_locomotion("000001", 0).joints)
    agreeing = feature_consistency(features)
    assert agreeing["rotations_m"] < 1e-4 and agreeing["velocities_m"] < 1e-4
    noisy = features.copy()
    noisy[:, ROT6D] += np.random.default_rng(0).normal(0.0, 0.2, noisy[:, ROT6D].shape)
    assert feature_consistency(noisy)["rotations_m"] > 0.02
