"""Resampling joint-position sequences to another frame rate."""

from __future__ import annotations

import numpy as np

# Rates closer than this (relative) are treated as equal, so a "Frame Time: 0.05" file is
# not interpolated on its way to 20 fps.
_SAME_RATE_TOLERANCE = 1e-6
_FRAME_TOLERANCE = 1e-4


def resampled_length(num_frames: int, src_fps: float, dst_fps: float) -> int:
    """Number of frames at ``dst_fps`` that fit in ``num_frames`` frames at ``src_fps``."""
    if num_frames < 1:
        return 0
    duration = (num_frames - 1) / src_fps
    # The tolerance absorbs frame times printed with few digits (0.0333333 for 30 fps).
    return int(np.floor(duration * dst_fps + _FRAME_TOLERANCE)) + 1


def resample_positions(joints: np.ndarray, src_fps: float, dst_fps: float) -> np.ndarray:
    """Linearly interpolate positions from ``src_fps`` to ``dst_fps``.

    Output frame k is the source at time k / dst_fps; the last output frame is the last one
    that does not extrapolate past the final source frame. Linear interpolation on positions
    shortens bones by the chord error between samples (sub-millimetre at mocap rates);
    downsampling by an integer factor (120 -> 20 fps) hits source frames exactly.

    Args:
        joints: (T, ...) positions; any trailing shape.
        src_fps: frame rate of ``joints``.
        dst_fps: wanted frame rate.

    Returns:
        (T', ...) positions at ``dst_fps``, float64.
    """
    if src_fps <= 0 or dst_fps <= 0:
        raise ValueError(f"frame rates must be positive, got {src_fps} -> {dst_fps}")
    joints = np.asarray(joints, dtype=np.float64)
    if abs(src_fps - dst_fps) <= _SAME_RATE_TOLERANCE * dst_fps or len(joints) < 2:
        return joints.copy()
    num_out = resampled_length(len(joints), src_fps, dst_fps)
    source_index = np.minimum(np.arange(num_out) * (src_fps / dst_fps), len(joints) - 1)
    lower = np.minimum(np.floor(source_index).astype(np.int64), len(joints) - 2)
    weight = (source_index - lower).reshape((-1,) + (1,) * (joints.ndim - 1))
    return (1.0 - weight) * joints[lower] + weight * joints[lower + 1]
