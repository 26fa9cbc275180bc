"""The 22-joint SMPL skeleton in HumanML3D order.

Names, parents, the kinematic chains and raw offset directions are HumanML3D's
(`paramUtil.t2m_raw_offsets`, `t2m_kinematic_chain`); bone lengths come from HumanML3D's
target skeleton (frame 0 of clip 000021), shipped in `data/humanml3d_target_skeleton.json`.
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources

import numpy as np

JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck",
    "left_collar", "right_collar", "head", "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist", "right_wrist",
)
NUM_JOINTS = 22
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}

# Parent of each joint (-1 for the pelvis).
PARENTS: np.ndarray = np.array(
    [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19], dtype=np.int64
)

# HumanML3D's kinematic chains: right leg, left leg, spine+head, right arm, left arm.
KINEMATIC_CHAIN: tuple[tuple[int, ...], ...] = (
    (0, 2, 5, 8, 11),
    (0, 1, 4, 7, 10),
    (0, 3, 6, 9, 12, 15),
    (9, 14, 17, 19, 21),
    (9, 13, 16, 18, 20),
)

# Unit direction of each joint from its parent in HumanML3D's reference pose (t2m_raw_offsets).
RAW_OFFSETS: np.ndarray = np.array(
    [
        [0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0],
        [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 1, 0], [1, 0, 0],
        [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0],
        [0, -1, 0],
    ],
    dtype=np.float64,
)

# Joint groups used across the project.
PELVIS = 0
LEFT_HIP, RIGHT_HIP = 1, 2
LEFT_KNEE, RIGHT_KNEE = 4, 5
LEFT_ANKLE, RIGHT_ANKLE = 7, 8
LEFT_FOOT, RIGHT_FOOT = 10, 11
LEFT_SHOULDER, RIGHT_SHOULDER = 16, 17
HEAD = 15
FOOT_JOINTS: tuple[int, ...] = (LEFT_ANKLE, RIGHT_ANKLE, LEFT_FOOT, RIGHT_FOOT)
# HumanML3D: fid_l = [7, 10], fid_r = [8, 11]; face_joint_indx = [r_hip, l_hip, r_shoulder, l_shoulder].
FEET_LEFT: tuple[int, int] = (LEFT_ANKLE, LEFT_FOOT)
FEET_RIGHT: tuple[int, int] = (RIGHT_ANKLE, RIGHT_FOOT)
FACE_JOINTS: tuple[int, int, int, int] = (RIGHT_HIP, LEFT_HIP, RIGHT_SHOULDER, LEFT_SHOULDER)


def _swap_permutation() -> np.ndarray:
    perm = np.arange(NUM_JOINTS)
    for i, name in enumerate(JOINT_NAMES):
        for a, b in (("left_", "right_"), ("right_", "left_")):
            if name.startswith(a):
                perm[i] = JOINT_INDEX[b + name[len(a):]]
    return perm


# LEFT_RIGHT_SWAP[i] is the joint that i becomes under a left/right mirror (an involution).
LEFT_RIGHT_SWAP: np.ndarray = _swap_permutation()
LEFT_JOINTS: tuple[int, ...] = tuple(i for i, n in enumerate(JOINT_NAMES) if n.startswith("left_"))
RIGHT_JOINTS: tuple[int, ...] = tuple(int(LEFT_RIGHT_SWAP[i]) for i in LEFT_JOINTS)


@lru_cache(maxsize=1)
def target_skeleton_positions() -> np.ndarray:
    """HumanML3D's target skeleton: 22 joint positions (metres, y up), shape (22, 3)."""
    text = resources.files("motion").joinpath("data/humanml3d_target_skeleton.json").read_text()
    positions = np.asarray(json.loads(text)["positions"], dtype=np.float64)
    positions.setflags(write=False)
    return positions


def bone_lengths(joints: np.ndarray) -> np.ndarray:
    """Length of each joint's bone to its parent, shape (..., 22); 0 for the pelvis."""
    joints = np.asarray(joints, dtype=np.float64)
    lengths = np.zeros(joints.shape[:-1])
    lengths[..., 1:] = np.linalg.norm(joints[..., 1:, :] - joints[..., PARENTS[1:], :], axis=-1)
    return lengths


@lru_cache(maxsize=1)
def bone_path_matrix() -> np.ndarray:
    """(22, 22) with [j, k] = 1 where bone k (joint k to its parent) lies on pelvis -> j."""
    path = np.zeros((NUM_JOINTS, NUM_JOINTS))
    for j in range(1, NUM_JOINTS):
        k = j
        while k > 0:
            path[j, k] = 1.0
            k = PARENTS[k]
    path.setflags(write=False)
    return path


def on_skeleton(joints: np.ndarray, lengths: np.ndarray | None = None, pelvis: np.ndarray | None = None) -> np.ndarray:
    """Joints (..., 22, 3) moved onto a skeleton: every bone keeps its direction from its
    parent and takes its length (`lengths` (22,), default the target skeleton's), the pelvis
    stays (or goes to `pelvis` (..., 3)). A bone of no length takes its rest direction."""
    joints = np.asarray(joints, dtype=np.float64)
    lengths = bone_lengths(target_skeleton_positions()) if lengths is None else np.asarray(lengths)
    bones = np.zeros_like(joints)
    bones[..., 1:, :] = joints[..., 1:, :] - joints[..., PARENTS[1:], :]
    norm = np.linalg.norm(bones, axis=-1, keepdims=True)
    directions = np.where(norm > 1e-9, bones / np.maximum(norm, 1e-12), RAW_OFFSETS)
    root = joints[..., :1, :] if pelvis is None else np.asarray(pelvis, dtype=np.float64)[..., None, :]
    return root + bone_path_matrix() @ (directions * lengths[:, None])


@lru_cache(maxsize=1)
def target_offsets() -> np.ndarray:
    """HumanML3D's target offsets: raw directions times target bone lengths, shape (22, 3)."""
    offsets = RAW_OFFSETS * bone_lengths(target_skeleton_positions())[:, None]
    offsets.setflags(write=False)
    return offsets


def forward_kinematics(
    local_rotations: np.ndarray, root_positions: np.ndarray, offsets: np.ndarray | None = None
) -> np.ndarray:
    """Joint positions from local rotation matrices.

    Args:
        local_rotations: (T, 22, 3, 3) rotation of each joint relative to its parent's frame;
            entry 0 is the global root rotation.
        root_positions: (T, 3) pelvis positions.
        offsets: (22, 3) rest offsets of each joint from its parent (default: `target_offsets()`).

    Returns:
        (T, 22, 3) joint positions.
    """
    local_rotations = np.asarray(local_rotations, dtype=np.float64)
    offsets = target_offsets() if offsets is None else np.asarray(offsets, dtype=np.float64)
    num_frames = local_rotations.shape[0]
    global_rot = np.empty_like(local_rotations)
    positions = np.empty((num_frames, NUM_JOINTS, 3))
    global_rot[:, 0] = local_rotations[:, 0]
    positions[:, 0] = root_positions
    for j in range(1, NUM_JOINTS):
        p = PARENTS[j]
        global_rot[:, j] = global_rot[:, p] @ local_rotations[:, j]
        positions[:, j] = positions[:, p] + global_rot[:, p] @ offsets[j]
    return positions
