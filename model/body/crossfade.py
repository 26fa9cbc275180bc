"""A motion taking over from the one before it over an overlap of frames (a crossfade).

The interaction model starts from one imposed frame of the walk and, from a walking pose it never
saw in SAMP, moves to its own in the next few frames: the pelvis 0.1-0.2 m a frame and the wrists
0.2-0.3 m where the walk moved 0.05 and 0.1 (issue 26's held-out joins). Started `frames` frames
before the walk's end instead, its first frames are faded in over the walk's last ones: frame j
of the overlap is (1 - w(j)) times the walk's joints plus w(j) times the new motion's, with
w(j) = sin^2(pi j / (2 frames)), 0 at the shared first frame and 1 at the last, so that the
new motion's first steps weigh nearly nothing and the difference of the two is taken on slowly.
The blended joints are put back on the skeleton by the caller's settle (`model.body.skeleton`).
"""

from __future__ import annotations

import numpy as np


def crossfade_weights(frames: int) -> np.ndarray:
    """(frames + 1,) w(j) = sin^2(pi j / (2 frames)) for j = 0 .. frames."""
    if frames < 1:
        raise ValueError(f"a crossfade needs at least 1 frame, got {frames}")
    return np.sin(0.5 * np.pi * np.arange(frames + 1) / frames) ** 2


def crossfade(lead: np.ndarray, motion: np.ndarray) -> np.ndarray:
    """(N, 22, 3) `motion` whose first len(lead) frames are faded in over `lead` (M, 22, 3), the
    frames of the motion before that it continues (its frame 0 is `motion`'s frame 0); M - 1 is
    the crossfade's length, M <= N."""
    lead, motion = np.asarray(lead), np.asarray(motion)
    if len(lead) < 2 or len(lead) > len(motion):
        raise ValueError(f"a lead of {len(lead)} frames cannot fade into a motion of {len(motion)}")
    weights = crossfade_weights(len(lead) - 1)[:, None, None]
    blended = motion.copy()
    blended[: len(lead)] = (1.0 - weights) * lead + weights * motion[: len(lead)]
    return blended
