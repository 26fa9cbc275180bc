"""Goal errors of a motion's last frame against its goal pose (paper §4.1), shared by the
navigation's and the interaction's metrics: xz position (m), heading (rad, wrapped to [0, π])
and pelvis height (m), of the last frame itself or of where the motion arrives (the goal frame
extrapolated at constant velocity from the two frames before it, which nothing imposes)."""

from __future__ import annotations

import numpy as np

from motion.geometry import wrap_to_pi
from motion.root import root_to_heading

GOAL_ERROR_UNITS = {"position_error": "m", "orientation_error": "rad", "height_error": "m"}
GOAL_ERRORS = tuple(GOAL_ERROR_UNITS)
ARRIVAL_ERRORS = tuple(f"arrival_{name}" for name in GOAL_ERRORS)


def pose_errors(pose: np.ndarray, goal: np.ndarray) -> tuple[float, float, float]:
    """(position xz m, orientation rad, height m) errors of a root pose (5,) against `goal` (5,)."""
    pose, goal = np.asarray(pose, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    position = float(np.hypot(pose[0] - goal[0], pose[2] - goal[2]))
    orientation = float(np.abs(wrap_to_pi(root_to_heading(pose) - root_to_heading(goal))))
    return position, orientation, float(abs(pose[1] - goal[1]))


def goal_errors(root: np.ndarray, goal: np.ndarray) -> tuple[float, float, float]:
    """`pose_errors` of `root`'s last frame (N, 5)."""
    return pose_errors(np.asarray(root)[-1], goal)


def arrival_pose(root: np.ndarray) -> np.ndarray:
    """(5,) the last frame of `root` (N >= 3, 5) extrapolated at constant velocity from frames
    N-3 and N-2: position and height linearly, heading by its wrapped turn."""
    root = np.asarray(root, dtype=np.float64)
    if len(root) < 3:
        raise ValueError(f"arrival needs at least 3 frames, got {len(root)}")
    before, last = root[-3], root[-2]
    heading = root_to_heading(last) + wrap_to_pi(root_to_heading(last) - root_to_heading(before))
    position = 2 * last[:3] - before[:3]
    return np.array([*position, np.cos(heading), np.sin(heading)])


def arrival_errors(root: np.ndarray, goal: np.ndarray) -> tuple[float, float, float]:
    """`pose_errors` of where `root` arrives (`arrival_pose`)."""
    return pose_errors(arrival_pose(root), goal)
