"""Analytic two-bone inverse kinematics (hip-knee-ankle, shoulder-elbow-wrist), batched."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion.synth.frames import normalize


@dataclass(frozen=True)
class TwoBoneSolution:
    """Unit directions of both bones and the middle joint's position, each (T, 3)."""

    upper: np.ndarray
    lower: np.ndarray
    middle: np.ndarray
    end: np.ndarray


def max_reach(upper_length: float, lower_length: float, min_bend_deg: float | np.ndarray):
    """Root-to-end distance when the middle joint is bent by `min_bend_deg`."""
    bend = np.radians(min_bend_deg)
    return np.sqrt(upper_length**2 + lower_length**2 + 2 * upper_length * lower_length
                   * np.cos(bend))


def solve_two_bone(
    root: np.ndarray, target: np.ndarray, upper_length: float, lower_length: float,
    pole: np.ndarray, soft_bend_deg: float = 10.0, min_bend_deg: float = 0.5,
) -> TwoBoneSolution:
    """Place the middle joint towards `pole`; the end reaches `target` when it can.

    Reach is exact while the middle joint bends at least `soft_bend_deg`; beyond that the
    distance saturates smoothly towards the reach at `min_bend_deg` ("soft IK"), so a limb
    never snaps straight. Callers that need exact reach keep targets within
    `max_reach(..., soft_bend_deg)` or check `end` against `target`.
    """
    offset = target - root
    dist = np.linalg.norm(offset, axis=-1)
    lo = abs(upper_length - lower_length) + 1e-6
    soft = float(max_reach(upper_length, lower_length, soft_bend_deg))
    span = float(max_reach(upper_length, lower_length, min_bend_deg)) - soft
    over = np.maximum(dist - soft, 0.0)
    d = np.clip(np.where(over > 0, soft + span * (1 - np.exp(-over / span)), dist), lo, None)
    u = normalize(offset)
    v = normalize(pole - np.sum(pole * u, axis=-1, keepdims=True) * u)
    cos_a = np.clip((upper_length**2 + d**2 - lower_length**2) / (2 * upper_length * d), -1, 1)
    sin_a = np.sqrt(1 - cos_a**2)
    middle = root + upper_length * (cos_a[:, None] * u + sin_a[:, None] * v)
    end = root + d[:, None] * u
    return TwoBoneSolution(normalize(middle - root), normalize(end - middle), middle, end)
