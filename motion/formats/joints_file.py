"""Joints of a motion file of any format the project reads."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motion.errors import MotionInputError
from motion.features import FEATURE_DIM, features_to_joints
from motion.formats.bvh import read_bvh
from motion.skeleton import NUM_JOINTS


def load_joints(path: Path, fps: float = 20.0) -> np.ndarray:
    """(T, 22, 3) joints from a joints .npy, a HumanML3D features .npy (T, 263) or a .bvh."""
    path = Path(path)
    if path.suffix == ".bvh":
        return read_bvh(path, target_fps=fps).joints
    if path.suffix != ".npy":
        raise MotionInputError(path, "expected a .npy (joints or features) or .bvh file", kind="unknown_format")
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as error:
        raise MotionInputError(path, f"unreadable .npy: {error}", kind="corrupt_npy") from error
    if array.ndim == 2 and array.shape[1] == FEATURE_DIM:
        return features_to_joints(array)
    if array.ndim == 3 and array.shape[1:] == (NUM_JOINTS, 3):
        return array
    raise MotionInputError(path, f"expected (T, 22, 3) joints or (T, 263) features, got {array.shape}",
                           kind="bad_shape")
