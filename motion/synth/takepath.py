"""Root paths of long takes, built from walks between points and holds in place."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion.synth.frames import minimum_jerk, wrap_angle
from motion.synth.paths import FPS, RootPath

RAMP_S = 1.2  # time to speed up from standing (and to slow down to a stop)
TURN_S = 1.4  # time to turn round at either end of a walk


@dataclass(frozen=True)
class Walk:
    """A walk from `start` to `end` (xz, metres) starting and ending at rest.

    `start_facing` is where the body faces before setting off; `end_facing`, when given, is
    where it faces on arrival, turning round during the last steps (to its left when
    `turn_left`, else to its right); `bend` bows the path sideways by that share of its length.
    """

    start: np.ndarray
    end: np.ndarray
    speed: float
    start_facing: float
    end_facing: float | None = None
    turn_left: bool = True
    bend: float = 0.0


def _bezier(start: np.ndarray, end: np.ndarray, bend: float, u: np.ndarray) -> np.ndarray:
    chord = end - start
    normal = np.array([chord[1], -chord[0]])
    mid = 0.5 * (start + end) + bend * normal
    u = u[:, None]
    return (1 - u) ** 2 * start + 2 * u * (1 - u) * mid + u**2 * end


def walk_frames(walk: Walk) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame floor positions (n, 3) and facing (n,) of a walk."""
    dense = _bezier(walk.start, walk.end, walk.bend, np.linspace(0, 1, 400))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    length = arc[-1]
    duration = length / walk.speed + RAMP_S
    n = int(np.ceil(duration * FPS)) + 1
    t = np.arange(n) / FPS
    speed = walk.speed * (minimum_jerk(t / RAMP_S) - minimum_jerk((t - duration + RAMP_S) / RAMP_S))
    travelled = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1])) / FPS])
    travelled *= length / max(travelled[-1], 1e-9)
    xz = np.stack([np.interp(travelled, arc, dense[:, k]) for k in (0, 1)], axis=1)
    tangent = np.gradient(dense, axis=0)
    travel_yaw = np.unwrap(np.arctan2(tangent[:, 0], tangent[:, 1]))
    travel = np.interp(travelled, arc, travel_yaw)
    travel += walk.start_facing - travel[0] + wrap_angle(travel[0] - walk.start_facing)
    facing = walk.start_facing + (travel - walk.start_facing) * minimum_jerk(t / TURN_S)
    if walk.end_facing is not None:
        delta = float(wrap_angle(walk.end_facing - travel[-1]))
        if walk.turn_left and delta < 0:
            delta += 2 * np.pi
        elif not walk.turn_left and delta > 0:
            delta -= 2 * np.pi
        facing += delta * minimum_jerk((t - duration + TURN_S) / TURN_S)
    position = np.stack([xz[:, 0], np.zeros(n), xz[:, 1]], axis=1)
    return position, facing


def hold_frames(position: np.ndarray, facing: float, num_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Standing (or sitting) still for `num_frames`."""
    return np.tile(position, (num_frames, 1)), np.full(num_frames, facing)


def concatenate(parts: list[tuple[np.ndarray, np.ndarray]]) -> RootPath:
    """One path from consecutive parts; facings are shifted by whole turns to join up."""
    positions, facings = [], []
    for position, facing in parts:
        if facings:
            facing = facing + (facings[-1][-1] - facing[0]) - wrap_angle(facings[-1][-1] - facing[0])
        positions.append(position)
        facings.append(facing)
    return RootPath(np.concatenate(positions), np.concatenate(facings))
