"""Gait parameters as functions of speed, after published adult gait kinematics.

Walking cadence rises from ~1.55 steps/s at 0.8 m/s to ~2.0 at 1.8 m/s with stance ~60% of the
stride; running holds 2.6-3.0 steps/s with stance under 40% (a flight phase), so step length
grows with speed (Perry & Burnfield, "Gait Analysis"; Novacheck 1998, "The biomechanics of
running").
Our feet are rigid (no heel, toe joint at the ball), so stance is a little shorter than measured
(duty 0.53-0.56 instead of 0.58-0.62): the ankle then stays within the leg's reach.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

GaitStyle = Literal["walk", "run", "backward", "sidestep"]

# Foot geometry on the target skeleton: the toe joint rests 2 cm above the floor and the ankle
# 8 cm, so a flat foot pitches its ankle-to-toe bone ~25 degrees down.
TOE_HEIGHT = 0.02
ANKLE_HEIGHT = 0.08


@dataclass(frozen=True)
class Person:
    """Per-clip individual variation (multipliers near 1 and a few offsets)."""

    cadence_scale: float = 1.0
    stance_width: float = 0.07
    toe_out_deg: float = 6.0
    arm_swing_scale: float = 1.0
    bob_scale: float = 1.0
    lean_deg: float = 0.0

    @classmethod
    def sample(cls, rng: np.random.Generator) -> "Person":
        """A random adult."""
        return cls(
            cadence_scale=float(rng.uniform(0.94, 1.06)),
            stance_width=float(rng.uniform(0.055, 0.085)),
            toe_out_deg=float(rng.uniform(3.0, 10.0)),
            arm_swing_scale=float(rng.uniform(0.75, 1.25)),
            bob_scale=float(rng.uniform(0.8, 1.2)),
            lean_deg=float(rng.uniform(-2.0, 3.0)),
        )


@dataclass(frozen=True)
class GaitParams:
    """Gait at given speeds; every field broadcasts with the speed array it was made from.

    Angles are radians, lengths metres; `duty` is the stance fraction of a stride; the body passes over
    the planted ankle `anchor` of the way through stance (the foot lands with the leg nearly
    straight and leaves with the knee bent, as the leg length allows); the pelvis
    is `2 * bob` below its top at `bob_phase` (steps after heel strike), at its top half a step on.
    """

    cadence: np.ndarray
    duty: np.ndarray
    half_width: np.ndarray
    swing_height: np.ndarray
    heel_strike: np.ndarray
    toe_off: np.ndarray
    pelvis_drop: np.ndarray
    bob: np.ndarray
    bob_phase: np.ndarray
    trunk_lean: np.ndarray
    arm_swing: np.ndarray
    elbow: np.ndarray
    pelvic_yaw: np.ndarray
    anchor: np.ndarray


STANDING_HALF_WIDTH = 0.1
SIDESTEP_LENGTH = 0.17


def _stance_half_width(speed: np.ndarray, moving: float) -> np.ndarray:
    """Feet stand under the hips and close in towards the line of travel as speed grows."""
    return np.interp(speed, [0.0, 0.6], [max(STANDING_HALF_WIDTH, moving), moving])


def gait_params(style: GaitStyle, speed: np.ndarray, person: Person = Person()) -> GaitParams:
    """Gait parameters of `style` at `speed` (m/s, array)."""
    v = np.asarray(speed, dtype=np.float64)
    ones = np.ones_like(v)
    lean = np.radians(person.lean_deg)
    if style == "run":
        cadence = (2.4 + 0.15 * v) * person.cadence_scale
        duty = np.clip(0.36 - 0.03 * (v - 2.0), 0.28, 0.36)
        # Running pelvis is lowest at mid-stance (duty after heel strike, in steps).
        return GaitParams(
            cadence=cadence, duty=duty,
            half_width=_stance_half_width(v, 0.6 * person.stance_width),
            swing_height=0.12 + 0.08 * np.clip(v - 2.0, 0, 2), heel_strike=np.radians(15) * ones,
            toe_off=np.radians(40) * ones, pelvis_drop=0.04 + 0.01 * v,
            bob=0.02 * person.bob_scale * ones, bob_phase=duty,
            trunk_lean=np.radians(6 + 1.5 * v) + lean,
            arm_swing=np.radians(30) * person.arm_swing_scale * ones,
            elbow=np.radians(85) * ones, pelvic_yaw=0.09 * ones, anchor=0.35 * ones,
        )
    walk_v = np.clip(v, 0.0, 2.0)
    # Above 1.3 m/s cadence rises a little faster than measured, keeping steps within reach.
    fast = np.maximum(walk_v - 1.3, 0.0)
    cadence = np.maximum(1.0 + 0.75 * walk_v - 0.1 * walk_v**2 + 0.3 * fast, 1.45) * person.cadence_scale
    # Backward walking and side-stepping land flatter and swing the arms less.
    if style == "walk":
        heel, toe, swing_scale, width, lift = np.radians(20), np.radians(50), 1.0, person.stance_width, 0.0
    elif style == "backward":
        heel, toe, swing_scale, width, lift = np.radians(3), np.radians(12), 0.5, person.stance_width + 0.02, 0.025
    else:
        heel, toe, swing_scale, width, lift = np.radians(3), np.radians(8), 0.15, 0.15, 0.02
        # Side steps stay short so the trailing foot closes in without crossing the lead foot.
        cadence = np.clip(v / SIDESTEP_LENGTH, 1.4, 2.6) * person.cadence_scale
    return GaitParams(
        cadence=cadence, duty=np.clip(0.58 - 0.03 * walk_v - 0.06 * fast, 0.53, 0.58),
        half_width=_stance_half_width(v, width), swing_height=(0.05 + lift + 0.03 * walk_v) * ones,
        heel_strike=heel * ones, toe_off=toe * ones, pelvis_drop=0.005 + 0.006 * walk_v,
        bob=(0.006 + 0.011 * walk_v) * person.bob_scale, bob_phase=np.zeros_like(v),
        trunk_lean=np.radians(1.5 + 1.5 * walk_v) * (1 if style != "backward" else -0.5) + lean,
        arm_swing=np.radians(20) * swing_scale * person.arm_swing_scale * ones,
        elbow=np.radians(12 + 8 * walk_v) * ones, pelvic_yaw=0.09 * ones, anchor=0.42 * ones,
    )
