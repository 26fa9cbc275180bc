"""Batched rotation matrices (about x and z; yaw is `motion.geometry.yaw_matrix`) and
orthonormal frames for the synthesizer.

Conventions: y up; yaw is a rotation about +y with positive yaw turning +Z towards +X, i.e. a
left turn (counterclockwise seen from above). All functions broadcast over leading axes.
"""

from __future__ import annotations

import numpy as np

from motion.geometry import yaw_matrix

UP = np.array([0.0, 1.0, 0.0])


def rot_x(angle: np.ndarray) -> np.ndarray:
    """Rotation about +x; shape (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(*np.shape(c), 3, 3)


def rot_z(angle: np.ndarray) -> np.ndarray:
    """Rotation about +z; shape (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(*np.shape(c), 3, 3)


def body_rotation(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Yaw about y, then roll about the body's forward z, then pitch about its lateral x.

    Positive pitch leans forward (+z), positive roll raises the left (+x) side.
    """
    return yaw_matrix(yaw) @ rot_z(roll) @ rot_x(pitch)


def heading(yaw: np.ndarray) -> np.ndarray:
    """Horizontal unit vector of a yaw angle, shape (..., 3)."""
    if np.ndim(yaw) == 0:  # the footstep planner's hot path
        return np.array([np.sin(yaw), 0.0, np.cos(yaw)])
    yaw = np.asarray(yaw, dtype=np.float64)
    return np.stack([np.sin(yaw), np.zeros_like(yaw), np.cos(yaw)], axis=-1)


def left_of(yaw: np.ndarray) -> np.ndarray:
    """Horizontal unit vector to the left of a yaw heading, shape (..., 3)."""
    return heading(np.asarray(yaw) + np.pi / 2)


def normalize(v: np.ndarray) -> np.ndarray:
    """Unit vectors along the last axis (zero vectors stay zero)."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(norm, 1e-12)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product on the last axis (cheaper than np.cross on many small vectors)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def orthonormal_frame(direction: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Columns: the unit direction, the reference made orthogonal to it, and their cross."""
    e1 = normalize(direction)
    e2 = normalize(reference - np.sum(reference * e1, axis=-1, keepdims=True) * e1)
    return np.stack([e1, e2, cross(e1, e2)], axis=-1)


def aim(
    rest_direction: np.ndarray, rest_reference: np.ndarray, direction: np.ndarray,
    reference: np.ndarray,
) -> np.ndarray:
    """Rotation taking `rest_direction` to `direction` and `rest_reference` towards `reference`."""
    rest = orthonormal_frame(np.asarray(rest_direction, float), np.asarray(rest_reference, float))
    return orthonormal_frame(direction, reference) @ np.swapaxes(rest, -1, -2)


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def minimum_jerk(u: np.ndarray) -> np.ndarray:
    """The quintic 0 -> 1 ease with zero velocity and acceleration at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def early_ease(u: np.ndarray) -> np.ndarray:
    """A 0 -> 1 ease with zero end velocities that covers most of the way early (~10 u^2)."""
    u = np.clip(u, 0.0, 1.0)
    return 1.0 - (1.0 - u) ** 4 * (1.0 + 4.0 * u)


def ease_to_speed(u: np.ndarray, end_speed: float) -> np.ndarray:
    """Quintic 0 -> 1 ease starting at rest and ending with slope `end_speed` (zero end
    accelerations); `end_speed` 0 is `minimum_jerk`."""
    u = np.clip(u, 0.0, 1.0)
    return minimum_jerk(u) + end_speed * u**3 * (-4.0 + u * (7.0 - 3.0 * u))
