"""Seated body targets: where hands rest for each style, a crossed leg, where the feet stand.

Everything is placed relative to the pelvis in the seat's frame (forward = seat facing), so a
style is a few offsets; the body solver reaches them with two-bone IK.
"""

from __future__ import annotations

import numpy as np

from motion.synth.frames import UP, heading, left_of, normalize
from motion.synth.gait import ANKLE_HEIGHT

STYLES = ("hands_on_lap", "arms_crossed", "leaning_back", "legs_crossed")
SIDES = (1.0, -1.0)  # left, right

# Pelvis joint above the seat surface: the buttocks (about 11 cm below it) rest on the seat.
PELVIS_ABOVE_SEAT = 0.11
LEAN_BACK_PITCH = -0.35  # rad of spine recline
LEAN_BACK_SLIDE = 0.06  # the pelvis slides forward on the seat when reclining


def hand_targets(style: str, pelvis: np.ndarray, facing: float) -> np.ndarray:
    """Wrist targets (N, 2, 3) of a hand style for pelvis positions (N, 3)."""
    f, l = heading(facing), left_of(facing)
    out = np.empty((len(pelvis), 2, 3))
    for k, side in enumerate(SIDES):
        if style == "arms_crossed":
            # Each hand tucks under the opposite upper arm; the left forearm lies on top.
            offset = 0.24 * f - side * 0.11 * l + (0.33 + 0.025 * side) * UP
        elif style == "leaning_back":
            offset = 0.02 * f + side * 0.25 * l - 0.02 * UP  # palms on the seat beside the hips
        else:
            offset = 0.30 * f + side * 0.10 * l + 0.09 * UP  # on the thighs
        out[:, k] = pelvis + offset
    return out


def elbow_poles(style: str, facing: float, num_frames: int) -> np.ndarray:
    """Directions (N, 2, 3) the elbows bend towards."""
    f, l = heading(facing), left_of(facing)
    out = np.empty((num_frames, 2, 3))
    for k, side in enumerate(SIDES):
        if style == "arms_crossed":
            pole = side * l - 0.6 * UP
        else:
            pole = side * 0.6 * l - f - 0.3 * UP
        out[:, k] = normalize(pole)
    return out


def crossed_leg(pelvis: np.ndarray, facing: float, side: float) -> tuple[np.ndarray, np.ndarray]:
    """Ankle target and knee front (each (N, 3)) of the leg on `side` crossed over the other."""
    f, l = heading(facing), left_of(facing)
    ankle = pelvis + 0.46 * f - 0.30 * UP - side * 0.13 * l
    knee_front = normalize(UP + 0.8 * f - side * 0.5 * l)
    return ankle, np.broadcast_to(knee_front, ankle.shape)



def feet_forward(seat_height: float, reach: float) -> float:
    """How far in front of the seated pelvis the feet stand: ~0.4 m, closer on high seats so
    the feet still reach the floor with the knees bent."""
    drop = seat_height + PELVIS_ABOVE_SEAT - ANKLE_HEIGHT
    return float(np.clip(np.sqrt(max(reach**2 - drop**2, 0.0)), 0.15, 0.42))
