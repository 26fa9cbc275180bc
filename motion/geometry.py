"""Rigid transforms about the y-up axis: yaw rotations, 4x4 placements, the x -> -x mirror.

Conventions: y up; a positive yaw turns +Z towards +X (x' = c x + s z, z' = -s x + c z), i.e. a
left turn seen from above. A (4, 4) matrix M acts on column vectors, world = M @ [p, 1], and is
applied to row arrays of points by `transform_points`.
"""

from __future__ import annotations

import numpy as np

# Reflection x -> -x: the mirrored room (HumanML3D mirroring negates x).
MIRROR_X: np.ndarray = np.diag([-1.0, 1.0, 1.0, 1.0])


def yaw_matrix(yaw: np.ndarray | float) -> np.ndarray:
    """Rotation about +y by `yaw` radians; shape (..., 3, 3) for yaws of shape (...)."""
    c, s = np.cos(yaw), np.sin(yaw)
    if np.ndim(yaw) == 0:
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(*np.shape(c), 3, 3)


def rotate_about_y(v: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    """Rotate vectors v (..., 3) by `angle` (radians, broadcast to v[..., 0]) about +y.

    Element-wise, without a matrix product: `v @ yaw_matrix(angle).T` up to rounding.
    `rotate_about_y([0, 0, 1], a) = [sin a, 0, cos a]`.
    """
    v = np.asarray(v, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    x, y, z, c, s = np.broadcast_arrays(v[..., 0], v[..., 1], v[..., 2], c, s)
    return np.stack([c * x + s * z, y, c * z - s * x], axis=-1)


def rigid_transform(yaw: np.ndarray | float, translation) -> np.ndarray:
    """(..., 4, 4) float64: rotation about +y by `yaw`, then `translation` (..., 3)."""
    rotation = yaw_matrix(yaw)
    matrix = np.zeros(rotation.shape[:-2] + (4, 4))
    matrix[..., :3, :3] = rotation
    matrix[..., :3, 3] = translation
    matrix[..., 3, 3] = 1.0
    return matrix


def transform_points(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) affine matrix to points (..., 3)."""
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def mirror_transform(matrix: np.ndarray) -> np.ndarray:
    """A canonical -> world matrix seen in the mirrored world: MIRROR_X @ M @ MIRROR_X.

    Maps the mirrored canonical motion into the mirrored room.
    """
    return MIRROR_X @ matrix @ MIRROR_X


def yaw_translation_fit(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The (4, 4) rotation about +y plus translation that best maps `source` points onto `target`
    (least squares over all points, shapes (..., 3))."""
    a = np.asarray(source, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(target, dtype=np.float64).reshape(-1, 3)
    a_xz, b_xz = a[:, [0, 2]] - a[:, [0, 2]].mean(0), b[:, [0, 2]] - b[:, [0, 2]].mean(0)
    # The angle t maximising sum(b . R(t) a) over (x, z), with R(t)(x, z) = (c x + s z, -s x + c z).
    cos_part = float((a_xz * b_xz).sum())
    sin_part = float((a_xz[:, 1] * b_xz[:, 0] - a_xz[:, 0] * b_xz[:, 1]).sum())
    matrix = rigid_transform(np.arctan2(sin_part, cos_part), np.zeros(3))
    matrix[:3, 3] = b.mean(0) - a.mean(0) @ matrix[:3, :3].T
    return matrix


def wrap_to_pi(angle: np.ndarray | float) -> np.ndarray | float:
    """Angles wrapped to (-π, π]."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def rounded(values: np.ndarray | tuple, digits: int = 2) -> tuple[float, ...]:
    """`values` as plain Python floats rounded to `digits`, for messages (a numpy scalar in a
    tuple prints as `np.float64(6.36)`)."""
    return tuple(round(float(v), digits) for v in np.ravel(values))
