"""Tests of the HumanML3D 263-d representation on procedural walking clips."""

from __future__ import annotations

import numpy as np
import pytest

from motion import features as F
from motion.seeding import item_rng
from motion.skeleton import (
    FACE_JOINTS,
    LEFT_ANKLE,
    NUM_JOINTS,
    RIGHT_ANKLE,
    bone_lengths,
    forward_kinematics,
    target_skeleton_positions,
)

FPS = 20
STRIDE_SECONDS = 1.2


def _rot_x(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    o, i = np.zeros_like(angle), np.ones_like(angle)
    return np.stack([i, o, o, o, c, -s, o, s, c], axis=-1).reshape(angle.shape + (3, 3))


def _rot_y(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    o, i = np.zeros_like(angle), np.ones_like(angle)
    return np.stack([c, o, s, o, i, o, -s, o, c], axis=-1).reshape(angle.shape + (3, 3))


def _rot_z(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    o, i = np.zeros_like(angle), np.ones_like(angle)
    return np.stack([c, -s, o, s, c, o, o, o, i], axis=-1).reshape(angle.shape + (3, 3))


def walking_clip(
    num_frames: int = 80,
    speed: float = 1.0,
    turn_deg_per_s: float = 0.0,
    yaw0_deg: float = 0.0,
    sway_deg: float = 0.0,
    twist_deg: float = 0.0,
    start: tuple[float, float, float] = (0.3, 0.0, -0.2),
) -> np.ndarray:
    """A walk on the target skeleton: legs and arms swing, the pelvis moves along its heading.

    The heading starts at yaw0 (0 = facing +Z, 90 = facing +X) and turns at a constant rate;
    `sway_deg` adds a pelvis yaw oscillation at the stride frequency that the path ignores,
    `twist_deg` a counter-rotating spine (shoulders against hips).
    The leg swing amplitude makes the stance foot nearly still at 1 m/s.
    """
    t = np.arange(num_frames) / FPS
    omega = 2 * np.pi / STRIDE_SECONDS
    heading = np.deg2rad(yaw0_deg + turn_deg_per_s * t)
    rotations = np.tile(np.eye(3), (num_frames, NUM_JOINTS, 1, 1))
    rotations[:, 0] = _rot_y(heading + np.deg2rad(sway_deg) * np.sin(omega * t))
    for hip, knee, shoulder, phase, side in ((1, 4, 17, 0.0, -1.0), (2, 5, 16, np.pi, 1.0)):
        rotations[:, hip] = _rot_x(-0.225 * np.sin(omega * t + phase))
        rotations[:, knee] = _rot_x(0.3 * np.clip(np.sin(omega * t + phase + 1.0), 0, None))
        abduction = _rot_z(np.full(num_frames, side * 0.25))  # arms held away from the body
        rotations[:, shoulder] = abduction @ _rot_x(-0.3 * np.sin(omega * t + phase))
    rotations[:, 18] = _rot_x(np.full(num_frames, -0.4))
    rotations[:, 3] = _rot_y(-np.deg2rad(twist_deg) * np.sin(omega * t))
    forward = np.stack([np.sin(heading), np.zeros(num_frames), np.cos(heading)], axis=-1)
    root = np.zeros((num_frames, 3))
    root[1:] = np.cumsum(forward[:-1] * speed / FPS, axis=0)
    root += np.asarray(start) + [0.0, 0.95, 0.0]
    return forward_kinematics(rotations, root)


def _place(joints: np.ndarray, yaw: float, shift: np.ndarray, scale: float) -> np.ndarray:
    return scale * joints @ _rot_y(np.array(yaw)).T + shift


def test_layout_slices_tile_the_263_dims() -> None:
    slices = [F.ROOT_ROT_VEL, F.ROOT_LIN_VEL, F.ROOT_Y, F.RIC, F.ROT6D, F.LOCAL_VEL, F.FOOT_CONTACT]
    sizes = [1, 2, 1, 21 * 3, 21 * 6, 22 * 3, 4]
    assert [s.stop - s.start for s in slices] == sizes
    assert all(a.stop == b.start for a, b in zip(slices, slices[1:]))
    assert slices[0].start == 0 and slices[-1].stop == F.FEATURE_DIM == 263


def test_straight_walk_along_x_hand_computed() -> None:
    joints = walking_clip(num_frames=60, speed=1.0, yaw0_deg=90.0)
    feats = F.joints_to_features(joints)
    assert feats.shape == (59, 263) and feats.dtype == np.float32
    # Facing and walking +X at 1 m/s, turned to +Z: 5 cm per frame forward, no turning.
    np.testing.assert_allclose(feats[:, F.ROOT_LIN_VEL], np.tile([0.0, 0.05], (59, 1)), atol=1e-6)
    np.testing.assert_allclose(feats[:, F.ROOT_ROT_VEL], 0.0, atol=1e-7)
    # The pelvis sits 0.95 m above the (straight-legged) lowest joint.
    lowest = 0.95 - joints[..., 1].min()
    np.testing.assert_allclose(feats[:, F.ROOT_Y], lowest, atol=1e-6)
    contacts = feats[:, F.FOOT_CONTACT]
    left_ankle, right_ankle = contacts[:, 0], contacts[:, 2]
    # Left mid-stance at 0.6 s (frame 12) and 1.8 s (frame 36), right at 0, 1.2 and 2.4 s.
    assert left_ankle[[12, 36]].tolist() == [1.0, 1.0]
    assert right_ankle[[12, 36]].tolist() == [0.0, 0.0]
    assert right_ankle[[24, 48]].tolist() == [1.0, 1.0]
    assert left_ankle[[24, 48]].tolist() == [0.0, 0.0]
    assert 0.2 < left_ankle.mean() < 0.8 and 0.2 < right_ankle.mean() < 0.8


def test_contacts_follow_the_threshold() -> None:
    joints = walking_clip(num_frames=40)
    canonical = F.canonicalize_joints(joints)
    ankles = canonical[:, [LEFT_ANKLE, RIGHT_ANKLE]]
    step = ((ankles[1:] - ankles[:-1]) ** 2).sum(-1)
    threshold = float(np.median(step))
    feats = F.joints_to_features(joints, feet_threshold=threshold)
    np.testing.assert_array_equal(feats[:, [259, 261]], (step < threshold).astype(np.float32))


def test_retarget_gives_target_bone_lengths_and_scales_the_root_path() -> None:
    joints = walking_clip(num_frames=30) * 1.3
    retargeted = F.retarget_to_target_skeleton(joints)
    target = bone_lengths(target_skeleton_positions())
    np.testing.assert_allclose(bone_lengths(retargeted), np.tile(target, (30, 1)), atol=1e-9)
    np.testing.assert_allclose(retargeted[:, 0], joints[:, 0] / 1.3, atol=1e-9)


def test_canonical_frame_and_placement_invariance() -> None:
    base = walking_clip(num_frames=50, turn_deg_per_s=20.0, sway_deg=8.0)
    canonical = F.canonicalize_joints(base)
    assert abs(canonical[..., 1].min()) < 1e-12
    np.testing.assert_allclose(canonical[0, 0, [0, 2]], 0.0, atol=1e-12)
    right_hip, left_hip, right_shoulder, left_shoulder = FACE_JOINTS
    first = canonical[0]
    across = first[right_hip] - first[left_hip] + first[right_shoulder] - first[left_shoulder]
    forward = np.cross([0.0, 1.0, 0.0], across)
    np.testing.assert_allclose(forward / np.linalg.norm(forward), [0.0, 0.0, 1.0], atol=1e-12)
    features = F.joints_to_features(base)
    rng = item_rng(0, "canonical-invariance")
    for _ in range(3):
        yaw, shift, scale = rng.uniform(-np.pi, np.pi), rng.uniform(-5, 5, 3), rng.uniform(0.7, 1.4)
        placed = _place(base, yaw, shift, scale)
        np.testing.assert_allclose(F.canonicalize_joints(placed), canonical, atol=1e-9)
        np.testing.assert_allclose(F.joints_to_features(placed), features, atol=2e-5)


def test_clip_facing_exactly_minus_z_is_finite_and_continuous() -> None:
    backwards = F.joints_to_features(walking_clip(num_frames=30, yaw0_deg=180.0))
    nearly = F.joints_to_features(walking_clip(num_frames=30, yaw0_deg=180.0 - 1e-6))
    np.testing.assert_allclose(backwards, nearly, atol=1e-5)


@pytest.mark.parametrize(("sway_deg", "twist_deg"), [(0.0, 0.0), (10.0, 15.0)])
def test_round_trip_straight_walk(sway_deg: float, twist_deg: float) -> None:
    clip = walking_clip(num_frames=120, sway_deg=sway_deg, twist_deg=twist_deg)
    joints = _place(clip, 2.0, np.array([1.0, 0.2, -3.0]), 1.1)
    recovered = F.features_to_joints(F.joints_to_features(joints))
    assert recovered.shape == (119, 22, 3)
    np.testing.assert_allclose(recovered, F.canonicalize_joints(joints)[:-1], atol=1e-4)


def test_turning_within_half_a_turn_round_trips() -> None:
    # The smoothed heading stays within (-180, 180) degrees of +Z: HumanML3D recovers it exactly.
    joints = walking_clip(num_frames=200, turn_deg_per_s=-15.0, sway_deg=5.0)
    feats = F.joints_to_features(joints)
    canonical = F.canonicalize_joints(joints)
    np.testing.assert_allclose(F.features_to_joints(feats), canonical[:-1], atol=1e-4)
    # Constant turning: away from the smoothing borders rot-vel is minus half the yaw step.
    np.testing.assert_allclose(feats[80:120, 0], np.deg2rad(15.0 / FPS) / 2, atol=1e-5)


def test_turning_past_half_a_turn_drifts_like_humanml3d() -> None:
    joints = walking_clip(num_frames=150, turn_deg_per_s=35.0, yaw0_deg=40.0)
    feats = F.joints_to_features(joints).astype(np.float64)
    canonical = F.canonicalize_joints(joints)[:-1]
    recovered = F.features_to_joints(feats).astype(np.float64)
    rot_vel = feats[1:, 0]  # frame 0 holds the absolute smoothed heading of frame 1
    flipped = np.flatnonzero(rot_vel > 0) + 1
    assert len(flipped) == 1 and np.all(rot_vel[rot_vel <= 0] < 0)
    k = int(flipped[0])
    np.testing.assert_allclose(recovered[: k + 1], canonical[: k + 1], atol=1e-4)
    # The flipped arcsin turns everything after frame k rigidly about the pelvis at frame k.
    delta = -4.0 * feats[k, 0]
    c, s = np.cos(delta), np.sin(delta)
    pivot = recovered[k, 0]
    rel = canonical[k + 1 :] - pivot
    expected_x = pivot[0] + c * rel[..., 0] + s * rel[..., 2]
    expected_z = pivot[2] - s * rel[..., 0] + c * rel[..., 2]
    np.testing.assert_allclose(recovered[k + 1 :, :, 0], expected_x, atol=1e-4)
    np.testing.assert_allclose(recovered[k + 1 :, :, 2], expected_z, atol=1e-4)
    np.testing.assert_allclose(recovered[..., 1], canonical[..., 1], atol=1e-5)
    assert np.abs(recovered - canonical).max() > 0.05


def test_ric_is_the_pose_relative_to_the_pelvis_in_a_yaw_frame() -> None:
    joints = walking_clip(num_frames=100, turn_deg_per_s=60.0, sway_deg=10.0)
    canonical = F.canonicalize_joints(joints)[:-1]
    ric = F.joints_to_features(joints)[:, F.RIC].reshape(-1, 21, 3)
    rel = canonical[:, 1:] - canonical[:, :1] * [1.0, 0.0, 1.0]
    np.testing.assert_allclose(ric[..., 1], rel[..., 1], atol=1e-5)
    np.testing.assert_allclose(
        np.hypot(ric[..., 0], ric[..., 2]), np.hypot(rel[..., 0], rel[..., 2]), atol=1e-5
    )


def test_features_match_humanml3d_reference_values() -> None:
    # Entries of HumanML3D's own process_file output (run on this clip with its repository
    # code) at a few frames: root, ric, rot6d, local velocity and contacts.
    clip = walking_clip(num_frames=90, turn_deg_per_s=25.0, sway_deg=6.0, twist_deg=15.0)
    joints = _place(clip, 0.7, np.array([2.0, 0.1, 1.0]), 1.05)
    feats = F.joints_to_features(joints)
    for (frame, dim), value in REFERENCE_VALUES.items():
        assert feats[frame, dim] == pytest.approx(value, abs=2e-5), (frame, dim)


REFERENCE_VALUES: dict[tuple[int, int], float] = {
    (0, 0): -0.04711666, (1, 0): -0.005495933, (47, 0): -0.01145784, (30, 1): -0.0002768207,
    (30, 2): 0.04999927, (60, 3): 0.8481632, (72, 33): 0.04085186, (7, 24): 0.1302062,
    (15, 36): 0.1466505, (21, 27): 0.1236322, (16, 145): 0.6866379, (71, 139): -0.9961857,
    (77, 73): -0.8932394, (51, 67): -0.6698501, (3, 225): 0.08721633, (8, 216): 0.02642149,
    (29, 228): 0.04657008, (38, 219): 0.09031431, (12, 259): 1.0, (24, 261): 1.0, (12, 262): 0.0,
    (10, 55): 0.2027058, (40, 57): 0.03709409, (10, 157): 0.9902681, (40, 159): 0.8461389,
    (60, 170): 0.06403261, (25, 172): -0.1783863,
}


def test_batched_recovery_matches_single() -> None:
    a = F.joints_to_features(walking_clip(num_frames=41, turn_deg_per_s=30.0))
    b = F.joints_to_features(walking_clip(num_frames=41, speed=0.5, yaw0_deg=50.0))
    batch = F.features_to_joints(np.stack([a, b]))
    assert batch.shape == (2, 40, 22, 3)
    np.testing.assert_array_equal(batch[1], F.features_to_joints(b))


@pytest.mark.parametrize(
    ("joints", "message"),
    [
        (np.zeros((10, 21, 3)), "shape"),
        (np.zeros((1, 22, 3)), "at least 2 frames"),
        (np.full((5, 22, 3), np.nan), "non-finite"),
    ],
)
def test_bad_joints_raise(joints: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        F.joints_to_features(joints)


def test_zero_length_bone_is_named() -> None:
    joints = walking_clip(num_frames=5)
    joints[3, 20] = joints[3, 18]  # left wrist onto left elbow
    with pytest.raises(ValueError, match="left_wrist at frame 3"):
        F.joints_to_features(joints)


def test_bad_features_raise() -> None:
    with pytest.raises(ValueError, match="263"):
        F.features_to_joints(np.zeros((4, 262)))
