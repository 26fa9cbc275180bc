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
