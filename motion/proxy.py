"""Body-surface proxy: a few hundred points on capsules around the bones of an average adult.

Each point is attached to a bone (parent joint -> child joint) by local coordinates in the
bone's frame: the fraction along the bone, and two offsets (metres) along the reference
direction made orthogonal to the bone and along their cross product. The reference is the
body's left-right axis (hips for the pelvis and legs, shoulders for the chest, arms and head),
so points are posed from joint positions alone. Used for chair contact (buttocks and thighs on
a seat, back against a backrest) and penetration.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from motion.skeleton import (
    JOINT_INDEX as J, LEFT_HIP, LEFT_SHOULDER, NUM_JOINTS, RIGHT_HIP, RIGHT_SHOULDER,
    target_offsets,
)

REGIONS = ("buttocks", "thighs", "back", "hands", "feet", "other")
HIPS = (LEFT_HIP, RIGHT_HIP)
SHOULDERS = (LEFT_SHOULDER, RIGHT_SHOULDER)


@dataclass(frozen=True)
class _Segment:
    """Points around one bone: an elliptical tube (radii lateral/depth at both ends) from
    `start` to `end` (fractions along the bone) with `rings` x `around` points."""

    parent: str
    child: str
    reference: tuple[int, int]
    radius: tuple[float, float]
    depth: tuple[float, float]
    rings: int
    around: int
    label: str = "other"
    start: float = 0.0
    end: float = 1.0
    back_label: str | None = None  # label of the points on the bone frame's +v (posterior) side


# Radii of an average adult (m): thighs 8 -> 5.5 cm, shanks 5.5 -> 4 cm, torso 15-17 cm wide.
SEGMENTS: tuple[_Segment, ...] = (
    _Segment("pelvis", "spine1", HIPS, (0.16, 0.15), (0.10, 0.10), 3, 12, back_label="back"),
    _Segment("spine1", "spine2", HIPS, (0.15, 0.155), (0.10, 0.105), 3, 14, back_label="back"),
    _Segment("spine2", "spine3", SHOULDERS, (0.155, 0.16), (0.105, 0.11), 3, 14, back_label="back"),
    _Segment("spine3", "neck", SHOULDERS, (0.17, 0.12), (0.11, 0.08), 3, 14, back_label="back"),
    _Segment("neck", "head", SHOULDERS, (0.055, 0.05), (0.055, 0.05), 2, 6, start=-0.3, end=0.3),
    _Segment("neck", "head", SHOULDERS, (0.09, 0.09), (0.10, 0.10), 3, 8, start=0.9, end=1.9),
    _Segment("left_hip", "left_knee", HIPS, (0.08, 0.055), (0.08, 0.055), 6, 10, "thighs"),
    _Segment("right_hip", "right_knee", HIPS, (0.08, 0.055), (0.08, 0.055), 6, 10, "thighs"),
    _Segment("left_knee", "left_ankle", HIPS, (0.055, 0.04), (0.055, 0.04), 4, 8),
    _Segment("right_knee", "right_ankle", HIPS, (0.055, 0.04), (0.055, 0.04), 4, 8),
    _Segment("left_ankle", "left_foot", HIPS, (0.04, 0.035), (0.035, 0.025), 3, 6, "feet", -0.3, 1.3),
    _Segment("right_ankle", "right_foot", HIPS, (0.04, 0.035), (0.035, 0.025), 3, 6, "feet", -0.3, 1.3),
    _Segment("left_shoulder", "left_elbow", SHOULDERS, (0.05, 0.04), (0.05, 0.04), 3, 8),
    _Segment("right_shoulder", "right_elbow", SHOULDERS, (0.05, 0.04), (0.05, 0.04), 3, 8),
    _Segment("left_elbow", "left_wrist", SHOULDERS, (0.04, 0.03), (0.04, 0.03), 3, 6),
    _Segment("right_elbow", "right_wrist", SHOULDERS, (0.04, 0.03), (0.04, 0.03), 3, 6),
    _Segment("left_elbow", "left_wrist", SHOULDERS, (0.045, 0.035), (0.025, 0.02), 2, 6, "hands", 1.05, 1.6),
    _Segment("right_elbow", "right_wrist", SHOULDERS, (0.045, 0.035), (0.025, 0.02), 2, 6, "hands", 1.05, 1.6),
)

# Buttocks: one ellipsoidal lobe per side behind and below the pelvis, in the frame of the
# pelvis -> spine1 bone (along = up, u = left, v = back); (along fraction, u, v) centre, radii.
BUTTOCK_CENTRE = (-0.45, 0.075, 0.05)
BUTTOCK_RADII = (0.065, 0.085, 0.075)  # vertical, lateral, depth (m)
BUTTOCK_RINGS, BUTTOCK_AROUND = 4, 8


def _tube(seg: _Segment) -> np.ndarray:
    """(n, 3) local coordinates of an elliptical tube."""
    along = np.linspace(seg.start, seg.end, seg.rings)
    mix = (along - seg.start) / max(seg.end - seg.start, 1e-9)
    angle = np.linspace(0, 2 * np.pi, seg.around, endpoint=False)
    # Stagger alternate rings so points cover the surface evenly.
    angle = angle[None, :] + (np.arange(seg.rings)[:, None] % 2) * np.pi / seg.around
    lateral = (1 - mix) * seg.radius[0] + mix * seg.radius[1]
    depth = (1 - mix) * seg.depth[0] + mix * seg.depth[1]
    u = lateral[:, None] * np.cos(angle)
    v = depth[:, None] * np.sin(angle)
    return np.stack([np.broadcast_to(along[:, None], u.shape), u, v], axis=-1).reshape(-1, 3)


def _buttock(side: float) -> np.ndarray:
    """Lower-back half of an ellipsoid lobe (the part that meets a seat)."""
    centre_t, centre_u, centre_v = BUTTOCK_CENTRE
    vertical, lateral, depth = BUTTOCK_RADII
    pelvis_length = float(np.linalg.norm(target_offsets()[J["spine1"]]))
    polar = np.linspace(np.pi * 0.45, np.pi, BUTTOCK_RINGS)  # from the side down to the bottom
    azimuth = np.linspace(-0.2 * np.pi, 1.2 * np.pi, BUTTOCK_AROUND)  # around, mostly behind
    p, a = np.meshgrid(polar, azimuth, indexing="ij")
    down = np.cos(p) * vertical
    u = centre_u * side + np.sin(p) * np.cos(a) * lateral
    v = centre_v + np.sin(p) * np.sin(a) * depth
    return np.stack([centre_t + down.ravel() / pelvis_length, u.ravel(), v.ravel()], axis=-1)


@dataclass(frozen=True)
class BodyProxy:
    """Surface points attached to bones.

    Attributes:
        bones: (B, 4) joints of each bone: parent, child, and the reference pair (a, b) whose
            difference a - b is the bone frame's reference direction.
        bone_of: (P,) the bone of each point.
        local: (P, 3) fraction along the bone and offsets (m) along the reference and normal.
        labels: (P,) region names, one of `REGIONS`.
    """

    bones: np.ndarray
    bone_of: np.ndarray
    local: np.ndarray
    labels: np.ndarray

    @classmethod
    @lru_cache(maxsize=1)
    def default(cls) -> "BodyProxy":
        """The average-adult proxy (about 600 points)."""
        bones: list[tuple[int, int, int, int]] = []
        bone_of, local, labels = [], [], []

        def add(parent: str, child: str, ref: tuple[int, int], pts: np.ndarray, lab: np.ndarray) -> None:
            key = (J[parent], J[child], *ref)
            if key not in bones:
                bones.append(key)
            bone_of.append(np.full(len(pts), bones.index(key)))
            local.append(pts)
            labels.append(lab)

        for seg in SEGMENTS:
            pts = _tube(seg)
            lab = np.full(len(pts), seg.label, dtype=object)
            if seg.back_label:
                lab[pts[:, 2] > 0.02] = seg.back_label
            add(seg.parent, seg.child, seg.reference, pts, lab)
        for side in (1.0, -1.0):
            pts = _buttock(side)
            add("pelvis", "spine1", HIPS, pts, np.full(len(pts), "buttocks", dtype=object))
        return cls(np.array(bones), np.concatenate(bone_of), np.concatenate(local),
                   np.concatenate(labels).astype(str))

    @property
    def num_points(self) -> int:
        """Number of surface points."""
        return int(len(self.labels))

    def region_mask(self, name: str) -> np.ndarray:
        """Boolean mask (P,) of the points in region `name`."""
        if name not in REGIONS:
            raise ValueError(f"unknown body region {name!r}; expected one of {REGIONS}")
        return self.labels == name

    def bone_frames(self, joints: np.ndarray) -> np.ndarray:
        """Per bone (T, B, 4, 3): start joint, bone vector, unit reference, unit normal."""
        start, end = joints[:, self.bones[:, 0]], joints[:, self.bones[:, 1]]
        bone = end - start
        axis = bone / np.maximum(np.linalg.norm(bone, axis=-1, keepdims=True), 1e-9)
        ref = joints[:, self.bones[:, 2]] - joints[:, self.bones[:, 3]]
        ref = ref - np.sum(ref * axis, -1, keepdims=True) * axis
        # A bone along the reference (a leg swung sideways) falls back to the up axis.
        weak = np.linalg.norm(ref, axis=-1, keepdims=True) < 1e-3
        ref = np.where(weak, np.array([0.0, 1.0, 0.0]) - axis[..., 1:2] * axis, ref)
        e2 = ref / np.maximum(np.linalg.norm(ref, axis=-1, keepdims=True), 1e-9)
        return np.stack([start, bone, e2, np.cross(axis, e2)], axis=-2)

    @property
    def weights(self) -> np.ndarray:
        """(P, B * 4) linear map from stacked bone frames to points."""
        w = np.zeros((self.num_points, len(self.bones), 4))
        rows = np.arange(self.num_points)
        w[rows, self.bone_of, 0] = 1.0
        w[rows, self.bone_of, 1:] = self.local
        return w.reshape(self.num_points, -1)

    def pose(self, joints: np.ndarray) -> np.ndarray:
        """Surface points (T, P, 3) for joints (T, 22, 3) (or (P, 3) for one pose (22, 3))."""
        joints = np.asarray(joints, dtype=np.float64)
        single = joints.ndim == 2
        joints = joints[None] if single else joints
        if joints.shape[1:] != (NUM_JOINTS, 3):
            raise ValueError(f"joints must have shape (T, 22, 3), got {joints.shape}")
        frames = self.bone_frames(joints).reshape(len(joints), -1, 3)
        points = np.einsum("pk,tkc->tpc", self.weights, frames)
        return points[0] if single else points
