"""Root trajectory (navigation) and interaction vectors from HumanML3D features.

Navigation root (paper §3.3): per frame `[x, y, z, cos θ, sin θ]` of the pelvis in the canonical
(first-frame) frame. θ is the heading about +y, 0 when facing +Z and positive turning +Z towards
+X, so that the forward direction `(forward_x, forward_z)` is `(sin θ, cos θ)`.
Interaction vector (paper §3.4): `[x, y, z, sin θ, cos θ]` (sine first) + the 263 features.
"""

from __future__ import annotations

import numpy as np

from motion.features import FEATURE_DIM, recover_root

ROOT_DIM = 5
INTERACTION_DIM = ROOT_DIM + FEATURE_DIM


def features_to_root(features: np.ndarray) -> np.ndarray:
    """(..., N, 263) -> (..., N, 5) float32 `[x, y, z, cos θ, sin θ]` of the recovered pelvis."""
    heading, position = recover_root(features)
    root = np.concatenate([position, np.cos(heading)[..., None], np.sin(heading)[..., None]], -1)
    return root.astype(np.float32)


def root_to_heading(root: np.ndarray) -> np.ndarray:
    """Heading angles θ in (-π, π] of (..., 5) navigation roots."""
    root = np.asarray(root)
    return np.arctan2(root[..., 4], root[..., 3])


def interaction_vector(features: np.ndarray) -> np.ndarray:
    """(..., N, 263) -> (..., N, 268) float32 `[x, y, z, sin θ, cos θ]` + the features."""
    root = features_to_root(features)
    return np.concatenate(
        [root[..., :3], root[..., 4:5], root[..., 3:4], np.asarray(features, np.float32)], axis=-1
    )


def split_interaction_vector(vector: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 268) -> (navigation root `[x, y, z, cos θ, sin θ]` (..., 5), features (..., 263))."""
    vector = np.asarray(vector)
    if vector.shape[-1] != INTERACTION_DIM:
        raise ValueError(f"interaction vectors need {INTERACTION_DIM} dims, got {vector.shape}")
    root = np.concatenate([vector[..., :3], vector[..., 4:5], vector[..., 3:4]], axis=-1)
    return root, vector[..., ROOT_DIM:]
