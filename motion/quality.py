"""Physical-plausibility metrics of joint sequences (20 fps, metres, y up, floor at y = 0).

The foot-skating ratio is the paper's (§4.2, after GMD): the share of frame transitions in which
a foot joint that is within 5 cm of the floor (in both frames) moves more than 2.5 cm
horizontally.
"""

from __future__ import annotations

import numpy as np

from motion.skeleton import (
    FOOT_JOINTS, JOINT_NAMES, LEFT_ANKLE, LEFT_HIP, LEFT_KNEE, NUM_JOINTS, PARENTS, RIGHT_ANKLE,
    RIGHT_HIP, RIGHT_KNEE,
)

FPS = 20
SKATE_HEIGHT_M = 0.05
SKATE_DISPLACEMENT_M = 0.025


def _group_limit(name: str) -> float:
    """Peak acceleration (m/s^2) a joint may reach at 20 fps.

    Trunk, head and shoulders: 30 (about 3 g, the body's vertical peak at foot strike in
    running). Ankles and toes: 150 (a running foot goes from standing to about twice the body
    speed and back within a ~0.4 s swing, 10-15 g). Knees: 130 (at the end of a 0.39 m thigh
    turning at up to ~800 deg/s in running: ~75 m/s^2 centripetal plus the swing's angular
    acceleration). Elbows: 60; wrists: 80 (the
    forearm in a running arm swing).
    """
    if name.endswith(("ankle", "foot")):
        return 150.0
    if name.endswith("knee"):
        return 130.0
    if name.endswith("elbow"):
        return 60.0
    if name.endswith("wrist"):
        return 80.0
    return 30.0


ACCELERATION_LIMITS: np.ndarray = np.array([_group_limit(n) for n in JOINT_NAMES])


def foot_skating_ratio(
    joints: np.ndarray, floor: float = 0.0, height: float = SKATE_HEIGHT_M,
    displacement: float = SKATE_DISPLACEMENT_M, foot_joints: tuple[int, ...] = FOOT_JOINTS,
) -> float:
    """Share of frame transitions in which any near-floor foot joint slides (paper §4.2)."""
    feet = np.asarray(joints)[:, list(foot_joints)]
    if len(feet) < 2:
        return 0.0
    low = feet[..., 1] - floor < height
    contact = low[:-1] & low[1:]
    slide = np.linalg.norm(np.diff(feet[..., [0, 2]], axis=0), axis=-1) > displacement
    return float(np.mean(np.any(contact & slide, axis=1)))


def floor_penetration(joints: np.ndarray, floor: float = 0.0) -> float:
    """Deepest any joint goes below the floor (metres, 0 when none does)."""
    return float(max(0.0, floor - np.asarray(joints)[..., 1].min()))


def knee_flexion_deg(joints: np.ndarray) -> np.ndarray:
    """Knee flexion (0 = straight) of the left and right leg, shape (T, 2), degrees."""
    joints = np.asarray(joints)
    out = []
    for hip, knee, ankle in ((LEFT_HIP, LEFT_KNEE, LEFT_ANKLE), (RIGHT_HIP, RIGHT_KNEE, RIGHT_ANKLE)):
        thigh = joints[:, knee] - joints[:, hip]
        shank = joints[:, ankle] - joints[:, knee]
        cos = np.sum(thigh * shank, -1) / (np.linalg.norm(thigh, axis=-1)
                                           * np.linalg.norm(shank, axis=-1))
        out.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.stack(out, axis=-1)


def joint_accelerations(joints: np.ndarray, fps: int = FPS) -> np.ndarray:
    """Magnitude of each joint's acceleration by central differences, shape (T-2, 22)."""
    joints = np.asarray(joints)
    return np.linalg.norm(joints[2:] - 2 * joints[1:-1] + joints[:-2], axis=-1) * fps**2


def acceleration_violations(joints: np.ndarray, fps: int = FPS) -> dict[str, float]:
    """Joints whose peak acceleration exceeds `ACCELERATION_LIMITS`: name -> peak (m/s^2)."""
    peaks = joint_accelerations(joints, fps).max(axis=0) if len(joints) > 2 else np.zeros(NUM_JOINTS)
    return {JOINT_NAMES[j]: float(peaks[j]) for j in np.where(peaks > ACCELERATION_LIMITS)[0]}


def bone_length_deviation(joints: np.ndarray) -> float:
    """Largest change of any bone's length from its first-frame length (metres)."""
    joints = np.asarray(joints)
    lengths = np.linalg.norm(joints[:, 1:] - joints[:, PARENTS[1:]], axis=-1)
    return float(np.abs(lengths - lengths[:1]).max())


def root_speed(joints: np.ndarray, fps: int = FPS) -> np.ndarray:
    """Horizontal pelvis speed between frames (m/s), shape (T-1,)."""
    return np.linalg.norm(np.diff(np.asarray(joints)[:, 0, [0, 2]], axis=0), axis=-1) * fps


# --- a body is a body: the skeleton, human poses, features that agree -----------------------

# A bone more than this far off its skeleton length (relative) is off the skeleton.
BONE_TOLERANCE = 0.01
# Joint limits of the plausibility check (degrees, and metres for the floor and the torso).
KNEE_BACKWARDS_DEG = 15.0  # a knee bent towards the toes by more than this
ELBOW_FOLDED_DEG = 160.0  # forearm folded back onto the upper arm beyond the human range
HIP_FLEXION_DEG = (-50.0, 150.0)  # extension .. flexion of the thigh in the pelvis's sagittal plane
HIP_ABDUCTION_DEG = (-45.0, 80.0)  # across the body .. out to the side
SHOULDER_EXTENSION_DEG = 80.0  # the upper arm behind the torso beyond this
FOOT_BELOW_FLOOR_M = 0.02
TORSO_RADIUS_M = 0.07  # a wrist, elbow, knee or ankle this close to the spine is inside the torso
# No joint of a body moves faster (m/s): the Loco-3D-FRONT walks' fastest joint moves 0.47 m in a
# frame at 20 fps (9.4 m/s; the test split's 0.32); a generated foot jumped 1.1 m in one.
JOINT_SPEED_MAX_M_S = 10.0
_TORSO = (0, 3, 6, 9, 12)  # pelvis, spine1, spine2, spine3, neck
_LIMB_POINTS = (18, 19, 20, 21, 4, 5, 7, 8)  # elbows, wrists, knees, ankles


def bone_length_ratios(joints: np.ndarray, lengths: np.ndarray | None = None) -> np.ndarray:
    """(T, 21) each bone's length over its skeleton length (default the target skeleton's)."""
    from motion.skeleton import bone_lengths, target_skeleton_positions

    reference = bone_lengths(target_skeleton_positions()) if lengths is None else np.asarray(lengths)
    return bone_lengths(joints)[..., 1:] / reference[1:]


def off_skeleton_frames(joints: np.ndarray, tolerance: float = BONE_TOLERANCE) -> np.ndarray:
    """(T,) bool: frames with a bone more than `tolerance` (relative) off its length on the
    dataset's skeleton: HumanML3D's target, or its mirror image (the mirrored rows' left and
    right bones have each other's lengths)."""
    from motion.skeleton import LEFT_RIGHT_SWAP, bone_lengths, target_skeleton_positions

    target = bone_lengths(target_skeleton_positions())
    return np.minimum(*(np.abs(bone_length_ratios(joints, lengths) - 1.0).max(axis=-1)
                        for lengths in (target, target[LEFT_RIGHT_SWAP]))) > tolerance


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip((_unit(a) * _unit(b)).sum(-1), -1.0, 1.0)))


def _segment_distance(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Distance of points (T, P, 3) to segments start-end (T, 3)."""
    axis = (end - start)[:, None]
    t = np.clip(((points - start[:, None]) * axis).sum(-1) / np.maximum((axis * axis).sum(-1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(points - (start[:, None] + t[..., None] * axis), axis=-1)


def implausible_frames(joints: np.ndarray, fps: float = 20.0) -> dict[str, np.ndarray]:
    """Per check, (T,) bool frames of a pose a human body cannot take (y up, floor at y = 0), at
    `fps` frames a second:

    - `knee_backwards`: a knee bent backwards (the hip on the toes' side of the shin's line) by
      more than `KNEE_BACKWARDS_DEG`;
    - `elbow_folded`: an elbow folded beyond `ELBOW_FOLDED_DEG` (positions alone cannot tell an
      elbow bent backwards: its hinge turns with the upper arm's twist);
    - `hip_range`: a thigh outside `HIP_FLEXION_DEG` in the pelvis's sagittal plane or outside
      `HIP_ABDUCTION_DEG` out of it;
    - `shoulder_range`: an upper arm behind the torso beyond `SHOULDER_EXTENSION_DEG`;
    - `foot_below_floor`: a foot joint more than `FOOT_BELOW_FLOOR_M` below the floor;
    - `limb_in_torso`: an elbow, wrist, knee or ankle within `TORSO_RADIUS_M` of the spine;
    - `joint_jump`: a joint that got there from the frame before faster than
      `JOINT_SPEED_MAX_M_S` (a body part thrown across a frame);

    and `any`: the frames that fail one of them.
    """
    j = np.asarray(joints, dtype=np.float64)
    right = _unit(j[:, RIGHT_HIP] - j[:, LEFT_HIP])
    up = _unit(j[:, 3] - j[:, 0] - ((j[:, 3] - j[:, 0]) * right).sum(-1, keepdims=True) * right)
    forward = np.cross(up, right)
    checks: dict[str, np.ndarray] = {}
    knees, hips = np.zeros(len(j), bool), np.zeros(len(j), bool)
    for hip, knee, ankle, toe, outward in ((LEFT_HIP, LEFT_KNEE, LEFT_ANKLE, 10, -right),
                                           (RIGHT_HIP, RIGHT_KNEE, RIGHT_ANKLE, 11, right)):
        thigh, shin = j[:, knee] - j[:, hip], j[:, ankle] - j[:, knee]
        axis = _unit(shin)
        # Off the shin's line, a bent knee leaves the hip behind, on the side away from the toes.
        to_hip = -thigh - (-thigh * axis).sum(-1, keepdims=True) * axis
        foot = j[:, toe] - j[:, ankle]
        toes = foot - (foot * axis).sum(-1, keepdims=True) * axis
        knees |= ((to_hip * toes).sum(-1) > 0) & (_angle_deg(thigh, shin) > KNEE_BACKWARDS_DEG)
        d = _unit(thigh)
        flexion = np.degrees(np.arctan2((d * forward).sum(-1), -(d * up).sum(-1)))
        abduction = np.degrees(np.arcsin(np.clip((d * outward).sum(-1), -1.0, 1.0)))
        hips |= ((flexion < HIP_FLEXION_DEG[0]) | (flexion > HIP_FLEXION_DEG[1])
                 | (abduction < HIP_ABDUCTION_DEG[0]) | (abduction > HIP_ABDUCTION_DEG[1]))
    checks["knee_backwards"], checks["hip_range"] = knees, hips
    checks["elbow_folded"] = np.zeros(len(j), bool)
    checks["shoulder_range"] = np.zeros(len(j), bool)
    torso_up = _unit(j[:, 12] - j[:, 0])
    for shoulder, elbow, wrist in ((16, 18, 20), (17, 19, 21)):
        upper, fore = j[:, elbow] - j[:, shoulder], j[:, wrist] - j[:, elbow]
        checks["elbow_folded"] |= _angle_deg(upper, fore) > ELBOW_FOLDED_DEG
        u = _unit(upper)
        extension = np.degrees(np.arctan2(-(u * forward).sum(-1), -(u * torso_up).sum(-1)))
        checks["shoulder_range"] |= extension > SHOULDER_EXTENSION_DEG
    checks["foot_below_floor"] = (j[:, list(FOOT_JOINTS), 1] < -FOOT_BELOW_FLOOR_M).any(axis=-1)
    limbs = j[:, list(_LIMB_POINTS)]
    spine = np.min([_segment_distance(limbs, j[:, a], j[:, b]) for a, b in zip(_TORSO[:-1], _TORSO[1:])], axis=0)
    checks["limb_in_torso"] = (spine < TORSO_RADIUS_M).any(axis=-1)
    steps = np.linalg.norm(np.diff(j, axis=0), axis=-1).max(axis=-1) if len(j) > 1 else np.zeros(0)
    checks["joint_jump"] = np.concatenate([[False], steps * fps > JOINT_SPEED_MAX_M_S])
    checks["any"] = np.any(list(checks.values()), axis=0)
    return checks


def feature_consistency(features: np.ndarray) -> dict[str, float]:
    """How far the parts of HumanML3D features (N, 263) agree (0 for a body's own features, up to
    HumanML3D's own rotation singularities): `rotations_m`, the mean distance between the joints
    of the root-relative positions and those of the 6-D rotations (`features_to_joints` vs
    `features_to_joints_by_rotations`); `velocities_m`, the mean distance between the stored
    joint velocities and the frame-to-frame steps of those positions (both in the heading frame)."""
    from motion.features import LOCAL_VEL, features_to_joints, features_to_joints_by_rotations, recover_root
    from motion.geometry import rotate_about_y

    features = np.asarray(features, dtype=np.float64)
    positions = features_to_joints(features).astype(np.float64)
    by_rotations = features_to_joints_by_rotations(features).astype(np.float64)
    heading, _ = recover_root(features)
    steps = rotate_about_y(positions[1:] - positions[:-1], -heading[:-1, None])
    stored = features[:-1, LOCAL_VEL].reshape(-1, NUM_JOINTS, 3)
    return {"rotations_m": float(np.linalg.norm(positions - by_rotations, axis=-1).mean()),
            "velocities_m": float(np.linalg.norm(steps - stored, axis=-1).mean()) if len(steps) else 0.0}
