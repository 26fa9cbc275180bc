"""Joint-name tables that map BVH skeletons onto the 22 SMPL joints (HumanML3D order).

Each table gives, for the pelvis, the spine and the LEFT side, the source joint name(s) that
play that SMPL joint's role (alternatives in a tuple); the right side is derived by swapping
Left/Right. ``None`` marks a joint that skeleton lacks: it is interpolated along its chain
(see `map_to_smpl`). Names are compared after `normalize_joint_name` (case, namespace prefix
such as ``mixamorig:``, rig prefixes such as MotionBuilder's ``Character1_`` and 3ds Max's
``Bip01 ``, separators), so ``LeftUpLeg``, ``leftupleg``, ``mixamorig:LeftUpLeg`` and
``Character1_LeftUpLeg`` are one name. Skeletons no table covers are mapped by their topology
(`motion.formats.bvh_mapping`) into the same `SkeletonMatch`.

Sources of the names:
  * ``smpl``: our own names, which are also the SMPL-X armature names of SAMP's motion capture
    (SAMP's Unity assets name the bones ``pelvis``, ``left_hip``, ..., ``spine3``, ``jaw``,
    ``left_index1``); SMPL's ``L_Hip``/``m_avg_L_Hip`` style is accepted as an alternative.
  * ``cmu``: the cgspeed BVH conversion of the CMU database (``LowerBack`` sits on ``Hips`` and
    ``Neck`` on ``Spine1``, so ``Spine``/``Spine1``/``Neck1`` carry the spine, spine2 is missing).
  * ``sfu``: the SFU Motion Capture Database (``Spine`` sits on ``Hips`` and ``LeftShoulder`` on
    ``Neck``, so spine1, spine3 and the collars are interpolated; ``Spine1`` is mid-back).
  * ``four_spine``: Vicon Shogun style with ``Spine``..``Spine3`` (also the SAMP-style list in
    the foundation issue); ``Spine`` is the lumbar joint next to the hips and is not used.
  * ``mixamo``: Mixamo (``mixamorig:`` prefix) and LAFAN1-like rigs with ``Spine``..``Spine2``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from motion.errors import MotionInputError
from motion.skeleton import JOINT_INDEX, JOINT_NAMES, NUM_JOINTS, PARENTS, bone_lengths
from motion.skeleton import target_skeleton_positions

_TableSpec = dict[str, tuple[str, ...] | None]

# Pelvis, spine and left-side joints only; right-side entries are derived in `_full_table`.
_TABLE_SPECS: dict[str, _TableSpec] = {
    "smpl": {
        "pelvis": ("pelvis",), "spine1": ("spine1",), "spine2": ("spine2",),
        "spine3": ("spine3",), "neck": ("neck",), "head": ("head",),
        "left_hip": ("left_hip", "l_hip"), "left_knee": ("left_knee", "l_knee"),
        "left_ankle": ("left_ankle", "l_ankle"), "left_foot": ("left_foot", "l_foot"),
        "left_collar": ("left_collar", "l_collar"),
        "left_shoulder": ("left_shoulder", "l_shoulder"),
        "left_elbow": ("left_elbow", "l_elbow"), "left_wrist": ("left_wrist", "l_wrist"),
    },
    "cmu": {
        "pelvis": ("Hips",), "spine1": ("Spine",), "spine2": None, "spine3": ("Spine1",),
        "neck": ("Neck1",), "head": ("Head",),
        "left_hip": ("LeftUpLeg",), "left_knee": ("LeftLeg",), "left_ankle": ("LeftFoot",),
        "left_foot": ("LeftToeBase",), "left_collar": ("LeftShoulder",),
        "left_shoulder": ("LeftArm",), "left_elbow": ("LeftForeArm",), "left_wrist": ("LeftHand",),
    },
    "four_spine": {
        "pelvis": ("Hips",), "spine1": ("Spine1",), "spine2": ("Spine2",),
        "spine3": ("Spine3",), "neck": ("Neck",), "head": ("Head",),
        "left_hip": ("LeftUpLeg",), "left_knee": ("LeftLeg",), "left_ankle": ("LeftFoot",),
        "left_foot": ("LeftToeBase", "LeftToe"), "left_collar": ("LeftShoulder",),
        "left_shoulder": ("LeftArm",), "left_elbow": ("LeftForeArm",), "left_wrist": ("LeftHand",),
    },
    "mixamo": {
        "pelvis": ("Hips",), "spine1": ("Spine",), "spine2": ("Spine1",),
        "spine3": ("Spine2",), "neck": ("Neck",), "head": ("Head",),
        "left_hip": ("LeftUpLeg",), "left_knee": ("LeftLeg",), "left_ankle": ("LeftFoot",),
        "left_foot": ("LeftToeBase", "LeftToe"), "left_collar": ("LeftShoulder",),
        "left_shoulder": ("LeftArm",), "left_elbow": ("LeftForeArm",), "left_wrist": ("LeftHand",),
    },
    "sfu": {
        "pelvis": ("Hips",), "spine1": None, "spine2": ("Spine1",), "spine3": None,
        "neck": ("Neck",), "head": ("Head",),
        "left_hip": ("LeftUpLeg",), "left_knee": ("LeftLeg",), "left_ankle": ("LeftFoot",),
        "left_foot": ("LeftToeBase", "LeftToe"), "left_collar": None,
        "left_shoulder": ("LeftArm",), "left_elbow": ("LeftForeArm",), "left_wrist": ("LeftHand",),
    },
}

# Joints that may be missing from a source skeleton, with the next joint along their chain.
# A missing joint is placed between its nearest present ancestor and descendant on the chain.
CHAIN_CHILD: dict[str, str] = {
    "spine1": "spine2", "spine2": "spine3", "spine3": "neck", "neck": "head",
    "left_collar": "left_shoulder", "right_collar": "right_shoulder",
}

_NAMESPACE = re.compile(r"^.*[:|]")
# Rig prefixes in front of every bone name: SMPL's FBX (m_avg_), MotionBuilder / HumanIK
# (Character1_), 3ds Max Biped (Bip01 , Bip001_), Character Creator (CC_Base_), Rigify (DEF-).
_RIG_PREFIX = re.compile(
    r"^(?:[mf]_avg_|character\d*_|bip\d+(?:[\s_]+|$)|cc_base_|def-)", re.IGNORECASE
)
_NON_ALNUM = re.compile(r"[^a-z0-9]")


def strip_rig_prefix(name: str) -> str:
    """A joint name without its namespace (``mixamorig:``) and rig prefix (``Character1_``,
    ``Bip01 ``, ``m_avg_``), case kept."""
    return _RIG_PREFIX.sub("", _NAMESPACE.sub("", name.strip()))


def normalize_joint_name(name: str) -> str:
    """Case-, namespace-, rig-prefix- and separator-insensitive key of a joint name."""
    return _NON_ALNUM.sub("", strip_rig_prefix(name).lower())


def _mirror_name(name: str) -> str:
    """The right-side counterpart of a left-side source name."""
    for left, right in (("Left", "Right"), ("left_", "right_"), ("l_", "r_")):
        if name.startswith(left):
            return right + name[len(left):]
    raise ValueError(f"not a left-side name: {name}")


def _full_table(spec: _TableSpec) -> dict[str, tuple[str, ...] | None]:
    table = dict(spec)
    for smpl_name, names in spec.items():
        if smpl_name.startswith("left_"):
            right = "right_" + smpl_name[len("left_"):]
            table[right] = None if names is None else tuple(_mirror_name(n) for n in names)
    return table


NAME_TABLES: dict[str, dict[str, tuple[str, ...] | None]] = {
    convention: _full_table(spec) for convention, spec in _TABLE_SPECS.items()
}


@dataclass(frozen=True)
class SkeletonMatch:
    """How a source skeleton maps onto the 22 SMPL joints.

    Attributes:
        convention: the name table that matched, or ``"topology"``
            (`motion.formats.bvh_mapping`).
        source_index: (22,) index of the source point for each SMPL joint (the file's joints in
            hierarchy order, then its End Sites); -1 where the joint is interpolated along its
            chain or estimated (``estimated``).
        estimated: toes the source lacks, as ``(smpl joint, source ankle, rest vector)``: the
            toe is the ankle plus the ankle's global rotation applied to the rest vector.
        sides: how left and right were told apart: ``"names"``, ``"geometry"`` (the rest pose
            and motion: left is up x forward) or ``"file order"`` (first chain left).
    """

    convention: str
    source_index: np.ndarray
    estimated: tuple[tuple[int, int, tuple[float, float, float]], ...] = ()
    sides: str = "names"

    @property
    def interpolated(self) -> tuple[str, ...]:
        """SMPL joints the source lacks (interpolated along their chain or estimated)."""
        return tuple(JOINT_NAMES[j] for j in np.flatnonzero(self.source_index < 0))


def _resolve(
    table: dict[str, tuple[str, ...] | None], keys: dict[str, int]
) -> tuple[np.ndarray, list[str]]:
    """Source index per SMPL joint under one table, and the SMPL joints it cannot find."""
    index = np.full(NUM_JOINTS, -1, dtype=np.int64)
    missing = []
    for smpl_name in JOINT_NAMES:
        names = table[smpl_name]
        if names is None:
            continue
        found = [keys[normalize_joint_name(n)] for n in names if normalize_joint_name(n) in keys]
        if found:
            index[JOINT_INDEX[smpl_name]] = found[0]
        else:
            missing.append(f"{smpl_name} ({' or '.join(names)})")
    return index, missing


def match_skeleton(source_names: list[str], path: str | Path) -> SkeletonMatch:
    """Pick the name table that covers the source skeleton.

    Tables are tried in the order of `NAME_TABLES`; among those whose named joints are all
    present, the one naming the most joints wins (first on ties).

    Raises:
        MotionInputError: no table matches; the message lists, for the closest table, the
            SMPL joints whose source names are missing.
    """
    keys: dict[str, int] = {}
    for i, name in enumerate(source_names):
        keys.setdefault(normalize_joint_name(name), i)
    best: SkeletonMatch | None = None
    closest: tuple[int, str, list[str]] | None = None
    for convention, table in NAME_TABLES.items():
        index, missing = _resolve(table, keys)
        if not missing:
            if best is None or (index >= 0).sum() > (best.source_index >= 0).sum():
                best = SkeletonMatch(convention, index)
        elif closest is None or len(missing) < closest[0]:
            closest = (len(missing), convention, missing)
    if best is not None:
        return best
    assert closest is not None
    _, convention, missing = closest
    raise MotionInputError(
        path,
        f"unknown skeleton: closest joint-name table '{convention}' lacks {', '.join(missing)}",
        kind="unknown_skeleton",
    )


@lru_cache(maxsize=1)
def target_depths() -> np.ndarray:
    """Arc length from the pelvis to each joint on the HumanML3D target skeleton."""
    lengths = bone_lengths(target_skeleton_positions())
    depth = np.zeros(NUM_JOINTS)
    for j in range(1, NUM_JOINTS):
        depth[j] = depth[PARENTS[j]] + lengths[j]
    return depth


def map_to_smpl(
    positions: np.ndarray, match: SkeletonMatch, rotations: np.ndarray | None = None
) -> np.ndarray:
    """Source positions (T, N, 3) -> SMPL joint positions (T, 22, 3).

    A joint the source lacks is placed on the segment from its nearest ancestor (present or
    already placed: parents come first) to its nearest present descendant along
    `CHAIN_CHILD`, at the fraction of arc length it has on the HumanML3D target skeleton (e.g.
    CMU's spine2 lands between Spine and Spine1 where HumanML3D's spine2 sits between its spine1
    and spine3; a missing collar between spine3 and the shoulder). An estimated toe follows its
    ankle's global rotation (``rotations``: (T, J, 3, 3) of the source joints; None is the rest
    pose).
    """
    present = match.source_index >= 0
    placed = present.copy()
    out = np.empty((positions.shape[0], NUM_JOINTS, 3))
    out[:, present] = positions[:, match.source_index[present]]
    for j, ankle, vector in match.estimated:
        turned = (np.asarray(vector) if rotations is None
                  else np.einsum("tab,b->ta", rotations[:, ankle], vector))
        out[:, j] = positions[:, ankle] + turned
        placed[j] = True
    depth = target_depths()
    for j in np.flatnonzero(~placed):
        ancestor = int(PARENTS[j])
        while not placed[ancestor]:
            ancestor = int(PARENTS[ancestor])
        descendant = JOINT_INDEX[CHAIN_CHILD[JOINT_NAMES[j]]]
        while not present[descendant]:
            descendant = JOINT_INDEX[CHAIN_CHILD[JOINT_NAMES[descendant]]]
        fraction = (depth[j] - depth[ancestor]) / (depth[descendant] - depth[ancestor])
        out[:, j] = out[:, ancestor] + fraction * (out[:, descendant] - out[:, ancestor])
        placed[j] = True
    return out
