"""Tests of the navigation root and interaction vector."""

from __future__ import annotations

import numpy as np
import pytest

from motion import features as F
from motion import root as R
from tests.motion.test_features import walking_clip


def test_straight_walk_along_x_faces_plus_z_in_the_canonical_frame() -> None:
    root = R.features_to_root(F.joints_to_features(walking_clip(num_frames=41, yaw0_deg=90.0)))
    assert root.shape == (40, 5) and root.dtype == np.float32
    np.testing.assert_allclose(root[:, 0], 0.0, atol=1e-6)
    np.testing.assert_allclose(root[:, 2], 0.05 * np.arange(40), atol=1e-5)
    np.testing.assert_allclose(root[:, 3:], np.tile([1.0, 0.0], (40, 1)), atol=1e-6)


def test_heading_sign_points_forward() -> None:
    # Turning right-handed about +y (+Z towards +X): θ grows, forward = (sin θ, cos θ).
    feats = F.joints_to_features(walking_clip(num_frames=80, turn_deg_per_s=40.0))
    root = R.features_to_root(feats)
    heading = R.root_to_heading(root)
    assert heading[0] == 0.0 and heading[-1] > np.deg2rad(100)
    # Mid-clip, where the time smoothing of the heading is symmetric, it follows the path.
    step = np.diff(root[:, [0, 2]], axis=0)[30:50]
    direction = step / np.linalg.norm(step, axis=-1, keepdims=True)
    np.testing.assert_allclose(direction, root[30:50, [4, 3]], atol=0.01)


def test_root_is_the_pelvis_of_the_recovered_joints() -> None:
    feats = F.joints_to_features(walking_clip(num_frames=90, turn_deg_per_s=-30.0, sway_deg=5.0))
    root = R.features_to_root(feats)
    np.testing.assert_allclose(root[:, :3], F.features_to_joints(feats)[:, 0], atol=1e-6)
    np.testing.assert_allclose(np.hypot(root[:, 3], root[:, 4]), 1.0, atol=1e-6)


def test_interaction_vector_order_and_split() -> None:
    feats = F.joints_to_features(walking_clip(num_frames=50, turn_deg_per_s=45.0))
    root = R.features_to_root(feats)
    vector = R.interaction_vector(feats)
    assert vector.shape == (49, 268)
    np.testing.assert_array_equal(vector[:, 3], root[:, 4])  # sin before cos
    np.testing.assert_array_equal(vector[:, 4], root[:, 3])
    np.testing.assert_array_equal(vector[:, 5:], feats)
    split_root, split_feats = R.split_interaction_vector(vector)
    np.testing.assert_array_equal(split_root, root)
    np.testing.assert_array_equal(split_feats, feats)


def test_batched_root_matches_single() -> None:
    a = F.joints_to_features(walking_clip(num_frames=31, turn_deg_per_s=30.0))
    b = F.joints_to_features(walking_clip(num_frames=31, speed=0.4))
    batch = R.interaction_vector(np.stack([a, b]))
    np.testing.assert_array_equal(batch[0], R.interaction_vector(a))


def test_split_rejects_wrong_width() -> None:
    with pytest.raises(ValueError, match="268"):
        R.split_interaction_vector(np.zeros((3, 263)))
