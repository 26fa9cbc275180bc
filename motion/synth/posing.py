"""Turn a designed body pose (trunk rotations, limb directions) into local rotations and joints.

Joints always come from `motion.skeleton.forward_kinematics` over the target skeleton's offsets,
so bone lengths are exact; the limb directions only choose the rotations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion.skeleton import NUM_JOINTS, PARENTS, RAW_OFFSETS, forward_kinematics, target_offsets
from motion.synth.frames import aim, normalize

# Rest-pose reference ("front") of every limb segment: knees point and elbows bend towards +z.
_REST_FRONT = np.array([0.0, 0.0, 1.0])
_REST_UP = np.array([0.0, 1.0, 0.0])
# The collar-to-shoulder bone points up and out so the shoulders sit above spine3, as in
# HumanML3D's reference pose (its raw offset points straight down).
COLLAR_LATERAL, COLLAR_UP = 0.45, 0.89

SPINE_CHAIN = (0, 3, 6, 9, 12)
LEFT_LEG, RIGHT_LEG = (1, 4, 7, 10), (2, 5, 8, 11)
LEFT_ARM, RIGHT_ARM = (13, 16, 18, 20), (14, 17, 19, 21)


def bone_length(joint: int) -> float:
    """Target-skeleton length of the bone ending at `joint`."""
    return float(np.linalg.norm(target_offsets()[joint]))


@dataclass(frozen=True)
class LimbPose:
    """Unit directions of the upper and lower bone and the limb's front, each (T, 3)."""

    upper: np.ndarray
    lower: np.ndarray
    front: np.ndarray


@dataclass(frozen=True)
class Trunk:
    """Global rotations and positions of the pelvis, spine, neck and collars."""

    rotations: dict[int, np.ndarray]
    positions: dict[int, np.ndarray]

    def axes(self, joint: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Left (x), up (y) and forward (z) axes of a trunk joint's frame, each (T, 3)."""
        r = self.rotations[joint]
        return r[..., 0], r[..., 1], r[..., 2]


def pose_trunk(root: np.ndarray, pelvis: np.ndarray, spine_locals: tuple[np.ndarray, ...]) -> Trunk:
    """Trunk from the root position, the global pelvis rotation and the local rotations of
    spine1, spine2, spine3 and neck (each (T, 3, 3))."""
    offsets = target_offsets()
    rot = {0: pelvis}
    pos = {0: root}
    for hip in (1, 2):
        pos[hip] = root + pelvis @ offsets[hip]
    for joint, local in zip(SPINE_CHAIN[1:], spine_locals, strict=True):
        parent = int(PARENTS[joint])
        pos[joint] = pos[parent] + rot[parent] @ offsets[joint]
        rot[joint] = rot[parent] @ local
    left, up, front = Trunk(rot, pos).axes(9)
    for collar, shoulder, side in ((13, 16, 1.0), (14, 17, -1.0)):
        pos[collar] = pos[9] + rot[9] @ offsets[collar]
        direction = normalize(side * COLLAR_LATERAL * left + COLLAR_UP * up)
        rot[collar] = aim(RAW_OFFSETS[shoulder], _REST_FRONT, direction, front)
        pos[shoulder] = pos[collar] + bone_length(shoulder) * direction
    return Trunk(rot, pos)


def assemble(
    trunk: Trunk,
    legs: tuple[LimbPose, LimbPose],
    feet: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    arms: tuple[LimbPose, LimbPose],
) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations (T, 22, 3, 3) and joints (T, 22, 3) of the whole body.

    Args:
        trunk: from `pose_trunk`.
        legs, arms: (left, right) limb directions.
        feet: (left, right) pairs of (ankle-to-toe direction, foot up vector).
    """
    rot = dict(trunk.rotations)
    for (hip, knee, ankle, _), leg, (toe_dir, foot_up) in zip((LEFT_LEG, RIGHT_LEG), legs, feet):
        rot[hip] = aim(RAW_OFFSETS[knee], _REST_FRONT, leg.upper, leg.front)
        rot[knee] = aim(RAW_OFFSETS[ankle], _REST_FRONT, leg.lower, leg.front)
        rot[ankle] = aim(RAW_OFFSETS[ankle + 3], _REST_UP, toe_dir, foot_up)
    for (_, shoulder, elbow, wrist), arm in zip((LEFT_ARM, RIGHT_ARM), arms):
        rot[shoulder] = aim(RAW_OFFSETS[elbow], _REST_FRONT, arm.upper, arm.front)
        rot[elbow] = aim(RAW_OFFSETS[wrist], _REST_FRONT, arm.lower, arm.front)
    num_frames = trunk.positions[0].shape[0]
    local = np.empty((num_frames, NUM_JOINTS, 3, 3))
    local[:, 0] = rot[0]
    for joint in range(1, NUM_JOINTS):
        parent = int(PARENTS[joint])
        if joint in rot:
            local[:, joint] = np.swapaxes(rot[parent], -1, -2) @ rot[joint]
        else:  # leaves (toes, head, wrists) carry no child: identity
            local[:, joint] = np.eye(3)
    return local, forward_kinematics(local, trunk.positions[0])
