"""A per-frame body plan (trunk angles, foot targets, arm angles or hand targets) and its
solution into local rotations and joints."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from motion.geometry import yaw_matrix
from motion.synth.footsteps import FootTrack
from motion.synth.frames import body_rotation, heading, normalize, rot_x, wrap_angle
from motion.synth.ik import max_reach, solve_two_bone
from motion.synth.posing import (
    LEFT_ARM, LEFT_LEG, RIGHT_ARM, RIGHT_LEG, LimbPose, Trunk, assemble, bone_length, pose_trunk,
)

# Share of the whole-spine bend taken by spine1, spine2 and spine3.
SPINE_SHARES = (0.35, 0.35, 0.30)
# The neck-to-head bone points straight forward in the rest pose; a 45-degree pitch stands
# the head up over the neck.
NECK_REST_PITCH = -np.pi / 4
# Knees bend at least this much wherever a foot must be reached exactly (soft IK above it).
MIN_KNEE_BEND_DEG = 10.0
# The knee of a planted leg bends this much more by the end of heel-off (pre-swing flexion).
PRE_SWING_KNEE_BEND_DEG = 20.0


@dataclass(frozen=True)
class ArmPlan:
    """Angle-driven arms (N, 2) in radians (left, right), optionally blended towards hand
    targets (N, 2, 3) with weights (N, 2) and elbow pole directions (N, 2, 3)."""

    flexion: np.ndarray
    abduction: np.ndarray
    elbow: np.ndarray
    hand_target: np.ndarray | None = None
    hand_weight: np.ndarray | None = None
    elbow_pole: np.ndarray | None = None


@dataclass(frozen=True)
class BodyPlan:
    """Everything that determines a pose, per frame (N frames)."""

    pelvis: np.ndarray
    pelvis_angles: np.ndarray  # (N, 3): yaw, pitch, roll
    spine_angles: np.ndarray  # (N, 3): yaw, pitch, roll of the whole spine relative to pelvis
    head_angles: np.ndarray  # (N, 2): neck yaw, pitch
    feet: tuple[FootTrack, FootTrack]
    knee_front: tuple[np.ndarray, np.ndarray]
    arms: ArmPlan

    def with_updates(self, **changes: object) -> "BodyPlan":
        """A copy with some fields replaced."""
        return replace(self, **changes)


def _trunk(plan: BodyPlan, pelvis: np.ndarray) -> Trunk:
    yaw, pitch, roll = plan.pelvis_angles.T
    spine = tuple(body_rotation(*(share * plan.spine_angles.T)) for share in SPINE_SHARES)
    neck = yaw_matrix(plan.head_angles[:, 0]) @ rot_x(NECK_REST_PITCH + plan.head_angles[:, 1])
    return pose_trunk(pelvis, body_rotation(yaw, pitch, roll), (*spine, neck))


def _leg_lengths(chain: tuple[int, ...]) -> tuple[float, float]:
    return bone_length(chain[1]), bone_length(chain[2])


def _reachable_trunk(plan: BodyPlan, iterations: int = 4) -> Trunk:
    """Lower the pelvis, smoothly, where a leg cannot reach its ankle target.

    Swinging feet count only in the second half of the swing (reaching to land); before that
    the soft leg IK simply pulls them in.
    """
    pelvis = plan.pelvis.copy()
    drop = np.zeros(pelvis.shape[0])
    for _ in range(iterations):
        trunk = _trunk(plan, pelvis)
        excess = np.zeros_like(drop)
        for chain, foot in zip((LEFT_LEG, RIGHT_LEG), plan.feet):
            reach = max_reach(*_leg_lengths(chain),
                              MIN_KNEE_BEND_DEG + PRE_SWING_KNEE_BEND_DEG * foot.heel_rise)
            offset = foot.ankle - trunk.positions[chain[0]]
            dist = np.linalg.norm(offset, axis=-1)
            # Lowering by dy shortens the leg by about dy * vertical / dist.
            gain = dist / np.maximum(-offset[:, 1], 0.3)
            binding = ~foot.swinging | (foot.swing_progress > 0.5)
            excess = np.maximum(excess, np.where(binding, (dist - reach) * gain, 0.0))
        if np.all(excess <= 1e-6):
            break
        drop += gaussian_filter1d(maximum_filter1d(np.maximum(excess, 0) * 1.2 + 2e-4, 5), 1.5)
        pelvis = plan.pelvis.copy()
        pelvis[:, 1] -= drop
    return trunk


def _angle_arm(trunk: Trunk, arms: ArmPlan, k: int, side: float) -> LimbPose:
    left, up, forward = trunk.axes(9)
    flex, abd, elbow = arms.flexion[:, k, None], arms.abduction[:, k, None], arms.elbow[:, k, None]
    upper = normalize(-np.cos(flex) * np.cos(abd) * up + np.sin(flex) * forward
                      + side * np.sin(abd) * left)
    front = normalize(forward - np.sum(forward * upper, -1, keepdims=True) * upper)
    lower = np.cos(elbow) * upper + np.sin(elbow) * front
    return LimbPose(upper, lower, front)


def _target_arm(trunk: Trunk, arms: ArmPlan, k: int, chain: tuple[int, ...]) -> LimbPose:
    shoulder = trunk.positions[chain[1]]
    ik = solve_two_bone(shoulder, arms.hand_target[:, k], bone_length(chain[2]),
                        bone_length(chain[3]), arms.elbow_pole[:, k])
    front = normalize(ik.lower - np.sum(ik.lower * ik.upper, -1, keepdims=True) * ik.upper)
    return LimbPose(ik.upper, ik.lower, front)


def _blend(a: LimbPose, b: LimbPose, weight: np.ndarray) -> LimbPose:
    w = weight[:, None]
    return LimbPose(*(normalize((1 - w) * x + w * y) for x, y in
                      ((a.upper, b.upper), (a.lower, b.lower), (a.front, b.front))))


def solve_body(plan: BodyPlan) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations (N, 22, 3, 3) and joints (N, 22, 3) realising `plan`."""
    trunk = _reachable_trunk(plan)
    legs = []
    for chain, foot, front in zip((LEFT_LEG, RIGHT_LEG), plan.feet, plan.knee_front):
        ik = solve_two_bone(trunk.positions[chain[0]], foot.ankle, *_leg_lengths(chain), front,
                            soft_bend_deg=MIN_KNEE_BEND_DEG)
        legs.append(LimbPose(ik.upper, ik.lower, front))
    arms = []
    for k, (chain, side) in enumerate(((LEFT_ARM, 1.0), (RIGHT_ARM, -1.0))):
        pose = _angle_arm(trunk, plan.arms, k, side)
        if plan.arms.hand_target is not None:
            pose = _blend(pose, _target_arm(trunk, plan.arms, k, chain), plan.arms.hand_weight[:, k])
        arms.append(pose)
    feet = tuple((foot.toe_direction, foot.up) for foot in plan.feet)
    return assemble(trunk, (legs[0], legs[1]), feet, (arms[0], arms[1]))


def knee_fronts(pelvis_yaw: np.ndarray, feet: tuple[FootTrack, FootTrack]) -> tuple[np.ndarray, ...]:
    """Knees point halfway from the pelvis heading towards each foot's heading (the twist
    between them capped at 60 degrees, so fast turning steps never flip a knee)."""
    out = []
    for foot in feet:
        foot_yaw = np.arctan2(foot.toe_direction[:, 0], foot.toe_direction[:, 2])
        twist = np.clip(wrap_angle(foot_yaw - pelvis_yaw), -np.pi / 3, np.pi / 3)
        out.append(heading(pelvis_yaw + 0.5 * twist))
    return tuple(out)
