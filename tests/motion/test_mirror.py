"""Tests of HumanML3D-style mirroring of joints, features, roots, captions and ids."""

from __future__ import annotations

import numpy as np
import pytest

from motion import features as F
from motion import mirror as M
from motion.root import features_to_root
from motion.skeleton import (
    LEFT_JOINTS,
    LEFT_RIGHT_SWAP,
    PARENTS,
    bone_lengths,
    target_skeleton_positions,
)
from tests.motion.test_features import walking_clip

CLIP = walking_clip(num_frames=100, turn_deg_per_s=30.0, sway_deg=8.0, twist_deg=15.0)


def test_mirror_joints_negates_x_and_swaps_sides() -> None:
    mirrored = M.mirror_joints(CLIP)
    np.testing.assert_array_equal(mirrored[:, 1, 0], -CLIP[:, 2, 0])  # left hip <- right hip
    np.testing.assert_array_equal(mirrored[:, 15], CLIP[:, 15] * [-1, 1, 1])  # head stays
    np.testing.assert_array_equal(M.mirror_joints(mirrored), CLIP)


def test_mirror_features_equals_features_of_mirrored_canonical_motion() -> None:
    # On canonical joints the only difference is the mirror itself: exact up to rounding.
    canonical = F.canonicalize_joints(CLIP)
    feats = F.canonical_joints_to_features(canonical)
    direct = F.canonical_joints_to_features(M.mirror_joints(canonical))
    np.testing.assert_allclose(M.mirror_features(feats), direct, atol=1e-6)


def _chain_asymmetry() -> float:
    """Largest left/right difference of summed target bone lengths from the pelvis."""
    lengths = bone_lengths(target_skeleton_positions())
    worst = 0.0
    for joint in LEFT_JOINTS:
        left, right, total = joint, int(LEFT_RIGHT_SWAP[joint]), 0.0
        while left > 0:
            total += abs(lengths[left] - lengths[right])
            left, right = PARENTS[left], PARENTS[right]
        worst = max(worst, total)
    return worst


def test_mirror_features_matches_mirrored_joints_through_retargeting() -> None:
    # HumanML3D retargets the mirrored clip to the same (slightly asymmetric) target skeleton,
    # and scales its root by the right-leg ratio: mirrored left bones keep left lengths. So
    # positions differ by up to the chain asymmetry (~2.5 cm), the root speed by the leg ratio
    # (~1.2 %); rotations (bone directions) and contacts are unaffected.
    lengths = bone_lengths(target_skeleton_positions())
    leg_ratio = (lengths[5] + lengths[8]) / (lengths[4] + lengths[7])
    mirrored = M.mirror_features(F.joints_to_features(CLIP))
    direct = F.joints_to_features(M.mirror_joints(CLIP))
    error = np.abs(mirrored - direct)
    assert error[:, F.ROOT_ROT_VEL].max() < 1e-6
    assert error[:, F.ROT6D].max() < 1e-5
    np.testing.assert_array_equal(mirrored[:, F.FOOT_CONTACT], direct[:, F.FOOT_CONTACT])
    assert error[:, F.ROOT_LIN_VEL].max() <= abs(1 - leg_ratio) * 0.05 + 1e-6
    assert error[:, F.RIC].max() <= _chain_asymmetry() + 1e-6
    assert error[:, F.LOCAL_VEL].max() < 0.005


def test_mirror_features_signs_recover_mirrored_joints() -> None:
    feats = F.joints_to_features(CLIP)
    recovered = F.features_to_joints(M.mirror_features(feats))
    np.testing.assert_allclose(recovered, M.mirror_joints(F.features_to_joints(feats)), atol=1e-6)
    np.testing.assert_array_equal(M.mirror_features(M.mirror_features(feats)), feats)


def test_mirror_features_swaps_contacts_and_flips_turning() -> None:
    feats = F.joints_to_features(CLIP)
    mirrored = M.mirror_features(feats)
    np.testing.assert_array_equal(mirrored[:, 259:261], feats[:, 261:263])
    np.testing.assert_array_equal(mirrored[:, 0], -feats[:, 0])
    np.testing.assert_array_equal(mirrored[:, 1:3], feats[:, 1:3] * [-1, 1])


def test_mirror_root_matches_root_of_mirrored_features() -> None:
    feats = F.joints_to_features(CLIP)
    root = features_to_root(feats)
    mirrored = features_to_root(M.mirror_features(feats))
    np.testing.assert_allclose(M.mirror_root(root), mirrored, atol=1e-6)
    np.testing.assert_array_equal(M.mirror_root(M.mirror_root(root)), root)


@pytest.mark.parametrize(
    ("caption", "expected"),
    [
        ("turns left, waves the right hand", "turns right, waves the left hand"),
        ("Left foot forward, then RIGHT", "Right foot forward, then LEFT"),
        ("spins clockwise, then Counterclockwise", "spins counterclockwise, then Clockwise"),
        ("circles counter-clockwise", "circles clockwise"),
        ("Anticlockwise turn", "Clockwise turn"),
        ("stands upright and walks leftwards", "stands upright and walks rightwards"),
        ("the left-hand side, rightmost chair", "the right-hand side, leftmost chair"),
        ("a bright light", "a bright light"),
    ],
)
def test_mirror_caption(caption: str, expected: str) -> None:
    assert M.mirror_caption(caption) == expected


def test_mirror_caption_twice_restores_canonical_spellings() -> None:
    text = "Turn LEFT, go right, circle clockwise then counterclockwise; upright."
    assert M.mirror_caption(M.mirror_caption(text)) == text
    assert M.mirror_caption(M.mirror_caption("anti-clockwise")) == "counterclockwise"


def test_mirror_motion_id() -> None:
    assert M.mirror_motion_id("000021") == "M000021"
    assert M.mirror_motion_id("M000021") == "000021"
    with pytest.raises(ValueError):
        M.mirror_motion_id("")
