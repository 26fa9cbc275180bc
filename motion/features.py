"""HumanML3D's 263-d motion representation: joints <-> features.

Reproduces `process_file` and `recover_from_ric` of HumanML3D's `motion_representation.ipynb`
(with `common/skeleton.py`, `common/quaternion.py`, `paramUtil.py`), quirks included:

- The per-frame root rotation comes from a facing direction whose hip term has the opposite
  sign of its shoulder term (HumanML3D's `inverse_kinematics_np` unpacks `face_joint_indx` as
  `l_hip, r_hip, ...`); it is Gaussian-smoothed over time (sigma 20 frames, mode nearest) and
  the first frame's root rotation is reset to the identity. The initial turn to +Z uses the
  consistent hips + shoulders direction instead.
- IK: every bone's global rotation is the shortest arc from its raw offset direction; the local
  rotation is relative to the previous joint of its kinematic chain, and the arm chains (which
  start at spine3) are relative to the root rotation, not to spine3.
- Root rotation velocity is `arcsin` of the y component of `r[t+1] * r[t]^-1`: the half-angle,
  and with the wrong sign on the frame where the smoothed heading crosses 180 degrees from
  +Z (the delta quaternion then has w < 0). That sign flip is the turning-clip drift of
  HumanML3D issue #178; clips whose heading stays within (-180, 180) degrees round-trip exactly.
- Root linear velocity is rotated by the next frame's root rotation, joint velocities by the
  current frame's.

The one deviation: where HumanML3D's `qbetween` divides 0 by 0 (a bone or the facing exactly
opposite its reference direction, e.g. a procedural clip facing exactly -Z) and its whole clip
becomes NaN, `motion.rotations.qbetween` returns a half-turn.

Layout (HumanML3D order): rot-vel 1, xz lin-vel 2, root height 1, ric 21x3, rot6d 21x6,
local velocity 22x3, foot contacts 4 (left ankle, left foot, right ankle, right foot).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.ndimage import gaussian_filter1d

from motion.geometry import rotate_about_y
from motion.rotations import (
    IDENTITY_QUATERNION,
    qbetween,
    qinv,
    qmul,
    qrot,
    quaternion_to_cont6d,
    quaternion_to_matrix,
)
from motion.skeleton import (
    FEET_LEFT,
    FEET_RIGHT,
    JOINT_NAMES,
    KINEMATIC_CHAIN,
    LEFT_HIP,
    LEFT_SHOULDER,
    NUM_JOINTS,
    PARENTS,
    RAW_OFFSETS,
    RIGHT_ANKLE,
    RIGHT_HIP,
    RIGHT_KNEE,
    RIGHT_SHOULDER,
    bone_lengths,
    on_skeleton,
    target_skeleton_positions,
)

FEATURE_DIM = 263
ROOT_ROT_VEL = slice(0, 1)
ROOT_LIN_VEL = slice(1, 3)
ROOT_Y = slice(3, 4)
RIC = slice(4, 67)
ROT6D = slice(67, 193)
LOCAL_VEL = slice(193, 259)
FOOT_CONTACT = slice(259, 263)

FEET_THRESHOLD = 0.002
HEADING_SMOOTHING_SIGMA = 20.0

_Y_AXIS = np.array([0.0, 1.0, 0.0])
_Z_AXIS = np.array([0.0, 0.0, 1.0])
_XZ = np.array([1.0, 0.0, 1.0])


@lru_cache(maxsize=1)
@lru_cache(maxsize=1)
def ik_reference() -> np.ndarray:
    """For each joint 1..21, the index into [root, joint 1..21] its local rotation is relative to.

    HumanML3D restarts every kinematic chain from the root rotation, so the first joint of each
    chain (hips, spine1 and the collars) refers to the root, the rest to the previous joint.
    """
    reference = np.zeros(NUM_JOINTS, dtype=np.int64)
    for chain in KINEMATIC_CHAIN:
        for previous, joint in zip(chain[1:-1], chain[2:]):
            reference[joint] = previous
    return reference[1:]


def _check_joints(joints: np.ndarray, min_frames: int) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3):
        raise ValueError(f"joints must have shape (T, {NUM_JOINTS}, 3), got {joints.shape}")
    if joints.shape[0] < min_frames:
        raise ValueError(f"joints need at least {min_frames} frames, got {joints.shape[0]}")
    if not np.isfinite(joints).all():
        raise ValueError("joints contain non-finite values")
    return joints


def _bone_directions(joints: np.ndarray) -> np.ndarray:
    """Unit direction of each bone (parent -> joint), (T, 22, 3) with the pelvis row zero."""
    bones = np.zeros_like(joints)
    bones[:, 1:] = joints[:, 1:] - joints[:, PARENTS[1:]]
    lengths = np.linalg.norm(bones, axis=-1)
    lengths[:, 0] = 1.0
    if (lengths < 1e-9).any():
        frame, joint = np.argwhere(lengths < 1e-9)[0]
        raise ValueError(f"zero-length bone to joint {JOINT_NAMES[joint]} at frame {frame}")
    return bones / lengths[..., None]


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if (norm < 1e-9).any():
        raise ValueError(f"degenerate {what}: hips and shoulders give no horizontal facing")
    return v / norm


def _forward_from_across(across: np.ndarray) -> np.ndarray:
    """HumanML3D's unnormalised horizontal forward: +y cross the unit across vector."""
    across = _unit(across, "across vector")
    return np.stack([across[..., 2], np.zeros(across.shape[:-1]), -across[..., 0]], axis=-1)


def retarget_to_target_skeleton(joints: np.ndarray) -> np.ndarray:
    """HumanML3D's `uniform_skeleton`: every bone keeps its direction, takes the target length.

    The pelvis path is scaled by the ratio of the target's right-leg length (knee + ankle bones)
    to the clip's on frame 0. HumanML3D gets there by IK then FK; the result is the same
    positions without the NaN its IK gives for a bone exactly opposite its rest direction.
    """
    joints = _check_joints(joints, min_frames=1)
    _bone_directions(joints)  # a bone of no length is an error here, not a rest direction
    target = bone_lengths(target_skeleton_positions())
    source = bone_lengths(joints[0])
    scale = (target[RIGHT_KNEE] + target[RIGHT_ANKLE]) / (source[RIGHT_KNEE] + source[RIGHT_ANKLE])
    return on_skeleton(joints, target, joints[:, 0] * scale)


def canonicalize_joints(joints: np.ndarray) -> np.ndarray:
    """HumanML3D's processed global positions of a (T, 22, 3) clip, shape (T, 22, 3).

    Retargets to the target skeleton, puts the lowest joint of the clip on y = 0, moves the
    first-frame pelvis to the xz origin and turns the first frame to face +Z.
    """
    positions = retarget_to_target_skeleton(joints)
    positions[..., 1] -= positions[..., 1].min()
    return _facing_positive_z(positions)


def _facing(frame: np.ndarray) -> np.ndarray:
    """The unit horizontal forward of one pose (22, 3), from its hips and shoulders."""
    across = (frame[RIGHT_HIP] - frame[LEFT_HIP]) + (frame[RIGHT_SHOULDER] - frame[LEFT_SHOULDER])
    return _unit(_forward_from_across(across), "first-frame facing")


def facing_heading(frame: np.ndarray) -> float:
    """The heading (about +y, 0 facing +Z, positive towards +X) a pose (22, 3) faces."""
    forward = _facing(np.asarray(frame, dtype=np.float64))
    return float(np.arctan2(forward[0], forward[2]))


def _facing_positive_z(positions: np.ndarray) -> np.ndarray:
    """`positions` moved so that the first frame's pelvis is at the xz origin, facing +Z."""
    positions = positions - positions[0, 0] * _XZ
    return qrot(qbetween(_facing(positions[0]), _Z_AXIS), positions)


def _root_rotations(positions: np.ndarray) -> np.ndarray:
    """HumanML3D's per-frame root quaternions (world -> heading frame), (T, 4)."""
    # HumanML3D's IK hip term is left minus right (see the module docstring).
    across = (positions[:, LEFT_HIP] - positions[:, RIGHT_HIP]) + (
        positions[:, RIGHT_SHOULDER] - positions[:, LEFT_SHOULDER]
    )
    forward = gaussian_filter1d(
        _forward_from_across(across), HEADING_SMOOTHING_SIGMA, axis=0, mode="nearest"
    )
    rotations = qbetween(_unit(forward, "smoothed facing"), _Z_AXIS)
    rotations[0] = IDENTITY_QUATERNION
    return rotations


def _local_rotations_cont6d(positions: np.ndarray, root_rotations: np.ndarray) -> np.ndarray:
    """HumanML3D's IK local rotations of joints 1..21 as cont6d, (T, 21, 6)."""
    global_rotations = qbetween(RAW_OFFSETS[1:], _bone_directions(positions)[:, 1:])
    with_root = np.concatenate([root_rotations[:, None], global_rotations], axis=1)
    local = qmul(qinv(with_root[:, ik_reference()]), global_rotations)
    return quaternion_to_cont6d(local)


def _foot_contacts(positions: np.ndarray, threshold: float) -> np.ndarray:
    """1 where a foot joint's squared displacement to the next frame is below threshold."""
    feet = positions[:, list(FEET_LEFT + FEET_RIGHT)]
    displacement = ((feet[1:] - feet[:-1]) ** 2).sum(axis=-1)
    return (displacement < threshold).astype(np.float64)


def canonical_joints_to_features(
    positions: np.ndarray, feet_threshold: float = FEET_THRESHOLD
) -> np.ndarray:
    """Features (T-1, 263) float32 of a clip already canonicalized by `canonicalize_joints`."""
    positions = _check_joints(positions, min_frames=2)
    num_frames = positions.shape[0]
    r_rot = _root_rotations(positions)

    delta = qmul(r_rot[1:], qinv(r_rot[:-1]))
    rot_vel = np.arcsin(np.clip(delta[:, 2:3], -1.0, 1.0))
    lin_vel = qrot(r_rot[1:], positions[1:, 0] - positions[:-1, 0])[:, [0, 2]]
    root_y = positions[:-1, 0, 1:2]

    relative = positions - positions[:, :1] * _XZ
    ric = qrot(r_rot[:, None], relative)[:-1, 1:]
    rot6d = _local_rotations_cont6d(positions, r_rot)[:-1]
    local_vel = qrot(r_rot[:-1, None], positions[1:] - positions[:-1])

    features = np.concatenate(
        [
            rot_vel,
            lin_vel,
            root_y,
            ric.reshape(num_frames - 1, -1),
            rot6d.reshape(num_frames - 1, -1),
            local_vel.reshape(num_frames - 1, -1),
            _foot_contacts(positions, feet_threshold),
        ],
        axis=-1,
    )
    if not np.isfinite(features).all():
        raise ValueError("features are not finite: degenerate pose in the clip")
    return features.astype(np.float32)


def joints_to_features(joints: np.ndarray, feet_threshold: float = FEET_THRESHOLD) -> np.ndarray:
    """HumanML3D features (T-1, 263) float32 of a (T, 22, 3) clip at 20 fps, in any placement."""
    joints = _check_joints(joints, min_frames=2)
    return canonical_joints_to_features(canonicalize_joints(joints), feet_threshold)


def skeleton_joints_to_features(joints: np.ndarray, feet_threshold: float = FEET_THRESHOLD) -> np.ndarray:
    """HumanML3D features (T-1, 263) of a (T, 22, 3) clip already on the target skeleton and on
    its floor (y = 0): unlike `joints_to_features`, the pelvis height is kept as it is (a clip
    whose lowest joint is above the floor, e.g. a person seated, keeps its height)."""
    joints = _check_joints(joints, min_frames=2)
    return canonical_joints_to_features(_facing_positive_z(joints), feet_threshold)


def _check_features(features: np.ndarray) -> np.ndarray:
    features = np.asarray(features, dtype=np.float64)
    if features.ndim < 2 or features.shape[-1] != FEATURE_DIM:
        raise ValueError(f"features must have shape (..., N, {FEATURE_DIM}), got {features.shape}")
    return features


def recover_root(features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """HumanML3D's `recover_root_rot_pos`: pelvis heading and position per frame.

    Args:
        features: (..., N, 263).

    Returns:
        heading (..., N): angle about +y, 0 facing +Z, the forward direction being
            `(sin heading, 0, cos heading)`; the first frame is 0 by construction.
        position (..., N, 3): pelvis position, xz integrated from the velocities.
    """
    features = _check_features(features)
    half_angle = np.zeros(features.shape[:-1])
    half_angle[..., 1:] = np.cumsum(features[..., :-1, 0], axis=-1)
    # HumanML3D's root quaternion (cos a, 0, sin a, 0) turns the world into the heading
    # frame, a rotation by 2a; the body's heading is its inverse.
    heading = -2.0 * half_angle
    step = np.zeros(features.shape[:-1] + (3,))
    step[..., 1:, 0] = features[..., :-1, 1]
    step[..., 1:, 2] = features[..., :-1, 2]
    position = np.cumsum(rotate_about_y(step, heading), axis=-2)
    position[..., 1] = features[..., 3]
    return heading, position


def _cont6d_to_matrix(cont6d: np.ndarray) -> np.ndarray:
    """HumanML3D's `cont6d_to_matrix`: Gram-Schmidt of the two stored columns, (..., 3, 3)."""
    x = cont6d[..., 0:3] / np.linalg.norm(cont6d[..., 0:3], axis=-1, keepdims=True).clip(1e-9)
    z = np.cross(x, cont6d[..., 3:6])
    z = z / np.linalg.norm(z, axis=-1, keepdims=True).clip(1e-9)
    return np.stack([x, np.cross(z, x), z], axis=-1)


def features_to_joints_by_rotations(features: np.ndarray) -> np.ndarray:
    """HumanML3D's `recover_from_rot`: (..., N, 263) -> (..., N, 22, 3) float32 joints by forward
    kinematics of the target skeleton from the features' 6-D local rotations and recovered root,
    with the IK's chains (each restarting from the root rotation). On consistent features it
    equals `features_to_joints`; on a network's it is the body its rotations describe, with
    every bone at its length."""
    features = _check_features(features)
    heading, position = recover_root(features)
    half = -heading / 2.0  # the root quaternion (cos a, 0, sin a, 0) turns the world by 2a = -heading
    zeros = np.zeros_like(half)
    root = quaternion_to_matrix(np.stack([np.cos(half), zeros, np.sin(half), zeros], axis=-1))
    local = _cont6d_to_matrix(features[..., ROT6D].reshape(features.shape[:-1] + (NUM_JOINTS - 1, 6)))
    lengths = bone_lengths(target_skeleton_positions())
    reference = ik_reference()
    rotations = [root]
    joints = [position]
    for joint in range(1, NUM_JOINTS):
        # with_root[k] is the root rotation for k = 0 and joint k's rotation otherwise.
        rotation = rotations[reference[joint - 1]] @ local[..., joint - 1, :, :]
        rotations.append(rotation)
        joints.append(joints[PARENTS[joint]] + lengths[joint] * (rotation @ RAW_OFFSETS[joint]))
    return np.stack(joints, axis=-2).astype(np.float32)


def features_to_joints(features: np.ndarray) -> np.ndarray:
    """HumanML3D's `recover_from_ric`: (..., N, 263) -> (..., N, 22, 3) float32 joints."""
    features = _check_features(features)
    heading, position = recover_root(features)
    ric = features[..., RIC].reshape(features.shape[:-1] + (NUM_JOINTS - 1, 3))
    joints = rotate_about_y(ric, heading[..., None])
    joints[..., 0] += position[..., None, 0]
    joints[..., 2] += position[..., None, 2]
    return np.concatenate([position[..., None, :], joints], axis=-2).astype(np.float32)
