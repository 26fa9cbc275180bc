"""One segment of a take with one fitted chair -> the stored frames of a sample (and its mirror).

Frames: the *world* of a sample is the take's frame after retargeting to HumanML3D's skeleton
(floor y = 0, the chair standing on it, where the fit placed it). What is stored is derived from
the stored features, as HumanML3D's `new_joints` are: a slice of `N + 1` take frames gives `N`
rows of features, of joints recovered from them in the canonical frame, and `joints_world` =
those joints mapped by `canonical_to_world` (a rotation about y plus a translation, fitted to the
slice). The fit is verified again on exactly those stored joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from motion.features import features_to_joints, joints_to_features
from motion.geometry import MIRROR_X, mirror_transform, transform_points, yaw_translation_fit
from motion.mirror import mirror_features, mirror_joints
from motion.root import features_to_root, interaction_vector
from sampaug.bps import bps_distances, object_center


@dataclass(frozen=True)
class SampleFrames:
    """A segment's stored motion: N frames, consistent with each other.

    Attributes:
        features: (N, 263) float32 HumanML3D features.
        joints_canonical: (N, 22, 3) recovered from `features` (canonical frame).
        canonical_to_world: (4, 4) canonical frame -> world (take) frame.
        joints_world: (N, 22, 3) `joints_canonical` in the world frame.
        fit_residual: largest distance (m) between `joints_world` and the take's joints on the
            anchor frames; HumanML3D's recovery drifts on some turns, so this is measured, not
            assumed to be 0.
    """

    features: np.ndarray
    joints_canonical: np.ndarray
    canonical_to_world: np.ndarray
    joints_world: np.ndarray
    fit_residual: float

    @property
    def num_frames(self) -> int:
        return len(self.features)

    def mirrored(self) -> SampleFrames:
        """The left-right mirror (x negated, sides swapped), exactly consistent again."""
        return SampleFrames(
            mirror_features(self.features), mirror_joints(self.joints_canonical),
            mirror_transform(self.canonical_to_world), mirror_joints(self.joints_world), self.fit_residual,
        )


def sample_frames(take_joints: np.ndarray, start: int, end: int, anchor: np.ndarray | None = None) -> SampleFrames:
    """Frames [start, end) of a retargeted take -> N = end - start - 1 stored frames.

    `canonical_to_world` is fitted on the `anchor` sample frames (default all): the seated ones,
    so that the body sits where the chair was fitted even when HumanML3D's recovery has turned
    the rest of the clip (its heading drifts by a constant after some 180-degree turns).
    """
    window = np.asarray(take_joints[start:end], dtype=np.float64)
    features = joints_to_features(window)
    canonical = features_to_joints(features).astype(np.float64)
    target = window[: len(canonical)]
    anchor = np.arange(len(canonical)) if anchor is None or len(anchor) == 0 else np.asarray(anchor)
    to_world = yaw_translation_fit(canonical[anchor], target[anchor])
    world = transform_points(to_world, canonical)
    residual = float(np.linalg.norm(world[anchor] - target[anchor], axis=-1).max())
    return SampleFrames(features, canonical.astype(np.float32), to_world, world.astype(np.float32), residual)


def mirror_object_transform(object_to_world: np.ndarray) -> np.ndarray:
    """The chair of the mirrored sample: the same placement seen in the x-negated world."""
    return MIRROR_X @ object_to_world


def canonical_bps(basis: np.ndarray, mesh: trimesh.Trimesh, object_to_world: np.ndarray,
                  canonical_to_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """BPS of the placed chair in the sample's canonical frame: the basis centred at the chair's
    bounding-box centre there. Returns (distances (n,) float32, centre (3,) float64)."""
    placed = mesh.copy().apply_transform(np.linalg.inv(canonical_to_world) @ object_to_world)
    center = object_center(placed)
    return bps_distances(basis, placed, center), center


def interaction_columns(frames: SampleFrames) -> dict[str, np.ndarray]:
    """`root` (N, 5), `interaction` (N, 268), `start_interaction` (268), `start_root` and
    `goal_root` (5, the root layout)."""
    interaction = interaction_vector(frames.features)
    root = features_to_root(frames.features)
    return {"root": root, "interaction": interaction,
            "start_interaction": interaction[0], "start_root": root[0], "goal_root": root[-1]}
