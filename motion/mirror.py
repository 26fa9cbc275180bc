"""Left-right mirroring in HumanML3D's convention: negate x, swap left and right.

`mirror_features` works on the 263-d features directly. Mirroring M = diag(-1, 1, 1) maps a
rotation R to M R M, so each joint's cont6d (first two columns c0, c1 of its local rotation)
becomes (-M c0, M c1) of its swapped joint: signs (+, -, -) then (-, +, +). Positions and
velocities take (-, +, +), the root rotation velocity and the x velocity flip, contacts swap.
"""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np

from motion.features import (
    FEATURE_DIM,
    FOOT_CONTACT,
    LOCAL_VEL,
    RIC,
    ROOT_LIN_VEL,
    ROOT_ROT_VEL,
    ROT6D,
)
from motion.skeleton import LEFT_RIGHT_SWAP, NUM_JOINTS

_MIRROR_X = np.array([-1.0, 1.0, 1.0])
_MIRROR_CONT6D = np.array([1.0, -1.0, -1.0, -1.0, 1.0, 1.0])
MIRROR_PREFIX = "M"


def mirror_joints(joints: np.ndarray) -> np.ndarray:
    """(..., 22, 3) joints of the mirrored motion: x negated, left and right joints swapped."""
    joints = np.asarray(joints)
    return joints[..., LEFT_RIGHT_SWAP, :] * _MIRROR_X.astype(joints.dtype)


def _block(start: int, joints: np.ndarray, signs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Source dims and signs of a per-joint block whose rows are `joints` (swapped in place)."""
    width = len(signs)
    order = {joint: row for row, joint in enumerate(joints)}
    rows = np.array([order[LEFT_RIGHT_SWAP[joint]] for joint in joints])
    source = start + (rows[:, None] * width + np.arange(width)).ravel()
    return source, np.tile(signs, len(joints))


@lru_cache(maxsize=1)
def _feature_permutation() -> tuple[np.ndarray, np.ndarray]:
    """For each mirrored feature dim, the source dim and its sign."""
    source = np.arange(FEATURE_DIM)
    sign = np.ones(FEATURE_DIM)
    sign[ROOT_ROT_VEL] = -1.0
    sign[ROOT_LIN_VEL.start] = -1.0  # x; z stays
    body = np.arange(1, NUM_JOINTS)
    for block, joints, signs in (
        (RIC, body, _MIRROR_X),
        (ROT6D, body, _MIRROR_CONT6D),
        (LOCAL_VEL, np.arange(NUM_JOINTS), _MIRROR_X),
    ):
        source[block], sign[block] = _block(block.start, joints, signs)
    contacts = FOOT_CONTACT.start
    source[FOOT_CONTACT] = contacts + np.array([2, 3, 0, 1])  # left (ankle, foot) <-> right
    return source, sign


def mirror_features(features: np.ndarray) -> np.ndarray:
    """(..., 263) HumanML3D features of the mirrored motion."""
    features = np.asarray(features)
    if features.shape[-1] != FEATURE_DIM:
        raise ValueError(f"features must have {FEATURE_DIM} dims, got {features.shape}")
    source, sign = _feature_permutation()
    return features[..., source] * sign.astype(features.dtype)


def mirror_root(root: np.ndarray) -> np.ndarray:
    """(..., 5) navigation roots `[x, y, z, cos θ, sin θ]` mirrored: x and θ negated."""
    root = np.asarray(root)
    return root * np.array([-1.0, 1.0, 1.0, 1.0, -1.0], dtype=root.dtype)


_CAPTION_SWAPS = {
    "left": "right",
    "right": "left",
    "clockwise": "counterclockwise",
    "counterclockwise": "clockwise",
    "counter-clockwise": "clockwise",
    "anticlockwise": "clockwise",
    "anti-clockwise": "clockwise",
}
# Whole words, also as the stem of leftward(s) / leftmost; "upright" or "bright" stay.
_CAPTION_PATTERN = re.compile(
    r"\b(counter-?clockwise|anti-?clockwise|clockwise|left|right)(?=(?:wards?|most)?\b)",
    re.IGNORECASE,
)


def _same_case(word: str, like: str) -> str:
    if like.isupper() and len(like) > 1:
        return word.upper()
    if like[0].isupper():
        return word[0].upper() + word[1:]
    return word


def mirror_caption(text: str) -> str:
    """Swap left/right and clockwise/counterclockwise, keeping capitalisation.

    The spellings counter-clockwise, anticlockwise and anti-clockwise become "clockwise", whose
    mirror is "counterclockwise": mirroring twice restores every caption up to that spelling.
    """
    return _CAPTION_PATTERN.sub(
        lambda m: _same_case(_CAPTION_SWAPS[m.group(1).lower()], m.group(1)), text
    )


def mirror_motion_id(motion_id: str) -> str:
    """HumanML3D's mirrored id: `000021` <-> `M000021`."""
    if not motion_id:
        raise ValueError("empty motion id")
    if motion_id.startswith(MIRROR_PREFIX):
        return motion_id[len(MIRROR_PREFIX) :]
    return MIRROR_PREFIX + motion_id
