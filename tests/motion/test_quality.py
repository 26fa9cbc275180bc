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
