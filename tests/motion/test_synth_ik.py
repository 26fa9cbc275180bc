"""Two-bone IK and the posing of limb directions into rotations."""

import numpy as np

from motion.synth.frames import aim, body_rotation, heading
from motion.synth.ik import max_reach, solve_two_bone


def test_reachable_targets_are_reached_with_exact_bone_lengths():
    rng = np.random.default_rng(0)
    root = np.zeros((50, 3))
    target = rng.normal(size=(50, 3))
    target *= (rng.uniform(0.2, float(max_reach(0.4, 0.43, 10.0)), 50) / np.linalg.norm(target, axis=1))[:, None]
    pole = np.tile([0.0, 0.0, 1.0], (50, 1))
    ik = solve_two_bone(root, target, 0.4, 0.43, pole)
    np.testing.assert_allclose(ik.end, target, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(ik.middle - root, axis=1), 0.4, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(ik.end - ik.middle, axis=1), 0.43, atol=1e-9)
    # The middle joint bends towards the pole.
    assert np.all(np.sum((ik.middle - 0.5 * target) * pole, axis=1) >= -1e-9)


def test_targets_out_of_reach_saturate_smoothly():
    far = np.linspace(0.8, 1.2, 41)
    target = np.stack([np.zeros_like(far), -far, np.zeros_like(far)], axis=1)
    ik = solve_two_bone(np.zeros((41, 3)), target, 0.4, 0.43, np.tile([0, 0, 1.0], (41, 1)))
    reached = np.linalg.norm(ik.end, axis=1)
    assert np.all(np.diff(reached) >= 0) and reached.max() < 0.83
    assert np.diff(reached).max() <= 0.01 + 1e-12  # never moves faster than the target


def test_aim_maps_rest_direction_and_keeps_reference():
    yaw = np.linspace(-3, 3, 7)
    direction = heading(yaw)
    r = aim(np.array([0, -1.0, 0]), np.array([0, 0, 1.0]), direction, np.tile([0, 1.0, 0], (7, 1)))
    np.testing.assert_allclose(r @ [0, -1.0, 0], direction, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0)
    np.testing.assert_allclose((r @ [0, 0, 1.0])[:, 1], 1.0, atol=1e-12)


def test_body_rotation_sign_conventions():
    r = body_rotation(np.radians(90.0), 0.0, 0.0)
    np.testing.assert_allclose(r @ [0, 0, 1.0], [1, 0, 0], atol=1e-12)  # left turn: +z -> +x
    lean = body_rotation(0.0, np.radians(30.0), 0.0)
    assert (lean @ [0, 1.0, 0])[2] > 0  # positive pitch leans forward
    roll = body_rotation(0.0, 0.0, np.radians(10.0))
    assert (roll @ [1.0, 0, 0])[1] > 0  # positive roll raises the left side
