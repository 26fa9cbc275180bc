"""Root paths: where the body travels (pelvis xz on the floor) and where it faces, per frame."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.ndimage import gaussian_filter1d

from motion.geometry import yaw_matrix
from motion.synth.frames import heading

FPS = 20


@dataclass(frozen=True)
class RootPath:
    """Per-frame floor position (N, 3) with y = 0 and facing yaw (N,) at `FPS`."""

    position: np.ndarray
    facing: np.ndarray

    @property
    def num_frames(self) -> int:
        """Number of frames."""
        return int(self.position.shape[0])

    @cached_property
    def times(self) -> np.ndarray:
        """Frame times in seconds."""
        return np.arange(self.num_frames) / FPS

    @cached_property
    def speed(self) -> np.ndarray:
        """Ground speed (m/s) per frame."""
        step = np.linalg.norm(np.diff(self.position, axis=0), axis=-1) * FPS
        return np.concatenate([step[:1], 0.5 * (step[1:] + step[:-1]), step[-1:]])

    @property
    def turn_rate(self) -> np.ndarray:
        """Facing yaw rate (rad/s) per frame."""
        return np.gradient(self.facing) * FPS

    def at(self, t: float) -> tuple[np.ndarray, float, float]:
        """Position, facing and speed at time `t` (seconds, clamped to the path)."""
        f = float(np.clip(t * FPS, 0, self.num_frames - 1))
        i = min(int(f), self.num_frames - 2)
        w = f - i
        pos = (1 - w) * self.position[i] + w * self.position[i + 1]
        facing = (1 - w) * self.facing[i] + w * self.facing[i + 1]
        return pos, float(facing), float((1 - w) * self.speed[i] + w * self.speed[i + 1])

    def canonical(self, frame: int) -> "RootPath":
        """The path moved so frame `frame` is at the origin facing +Z."""
        turn = yaw_matrix(-self.facing[frame])
        position = (self.position - self.position[frame]) @ turn.T
        return RootPath(position, self.facing - self.facing[frame])


def integrate_path(
    speed: np.ndarray, turn_rate: np.ndarray, facing_offset: np.ndarray | float = 0.0,
    smooth_s: float = 0.15,
) -> RootPath:
    """Integrate a speed profile (m/s) and travel-heading rate (rad/s) into a path.

    `facing_offset` is the facing relative to the travel heading (pi: backwards, +-pi/2: side
    steps). Profiles are smoothed with a Gaussian of `smooth_s` seconds so that accelerations
    stay human.
    """
    sigma = smooth_s * FPS
    speed = gaussian_filter1d(np.asarray(speed, dtype=np.float64), sigma, mode="nearest")
    turn_rate = gaussian_filter1d(np.asarray(turn_rate, dtype=np.float64), sigma, mode="nearest")
    travel = np.concatenate([[0.0], np.cumsum(turn_rate[:-1]) / FPS])
    velocity = heading(travel) * np.maximum(speed, 0.0)[:, None]
    position = np.concatenate([np.zeros((1, 3)), np.cumsum(velocity[:-1], axis=0) / FPS])
    facing = travel + gaussian_filter1d(np.broadcast_to(np.asarray(facing_offset, dtype=np.float64),
                                                        travel.shape), sigma, mode="nearest")
    return RootPath(position, facing)
