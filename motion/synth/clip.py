"""Results of the synthesizer."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class SynthClip:
    """A synthesized motion at 20 fps, metres, y up.

    Attributes:
        clip_id: the item id it was seeded from.
        joints: (T, 22, 3) joint positions (forward kinematics of the rotations).
        local_rotations: (T, 22, 3, 3) rotation of each joint in its parent's frame.
        root_positions: (T, 3) pelvis positions.
        captions: paraphrases describing the motion.
        params: the parameters the motion was generated from (JSON-serialisable).
    """

    clip_id: str
    joints: np.ndarray
    local_rotations: np.ndarray
    root_positions: np.ndarray
    captions: list[str]
    params: dict[str, Any]


@dataclass(frozen=True)
class SynthTake(SynthClip):
    """A long sitting take; `sidecar` holds the seat and the true phase boundaries."""

    sidecar: dict[str, Any] = field(default_factory=dict)
