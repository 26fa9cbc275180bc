"""Quaternion and rotation helpers in HumanML3D's conventions.

Quaternions are `[w, x, y, z]` arrays of shape (..., 4); every function broadcasts over the
leading dimensions. `qrot(q, v)` and the matrix of `q` act on column vectors.
"""

from __future__ import annotations

import numpy as np

IDENTITY_QUATERNION = np.array([1.0, 0.0, 0.0, 0.0])

# Below this norm the `qbetween` half-way quaternion is treated as antiparallel input.
_ANTIPARALLEL_EPS = 1e-9


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product on the last axis (faster than np.cross on small arrays)."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def qmul(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Hamilton product `q * r` (apply r first, then q)."""
    w1, x1, y1, z1 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    w2, x2, y2, z2 = r[..., 0], r[..., 1], r[..., 2], r[..., 3]
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def qinv(q: np.ndarray) -> np.ndarray:
    """Inverse of a unit quaternion (its conjugate)."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    qvec = q[..., 1:]
    uv = _cross(qvec, v)
    uuv = _cross(qvec, uv)
    return v + 2.0 * (q[..., :1] * uv + uuv)


def qbetween(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The shortest-arc unit quaternion rotating direction u onto direction v (HumanML3D).

    HumanML3D normalises `[|u||v| + u.v, u x v]`, which is 0/0 (NaN) for antiparallel input;
    there we return the half-turn about +y (about +x for vertical u) made perpendicular to u,
    the turn a body facing exactly backwards gets.
    """
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u, v = np.broadcast_arrays(u, v)
    w = np.sqrt((u * u).sum(-1) * (v * v).sum(-1)) + (u * v).sum(-1)
    q = np.concatenate([w[..., None], _cross(u, v)], axis=-1)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    antiparallel = norm[..., 0] < _ANTIPARALLEL_EPS
    if np.any(antiparallel):
        ua = u[antiparallel] / np.linalg.norm(u[antiparallel], axis=-1, keepdims=True)
        vertical = np.abs(ua[:, 1:2]) > 0.9
        helper = np.where(vertical, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        axis = helper - (helper * ua).sum(-1, keepdims=True) * ua
        q[antiparallel] = np.concatenate([np.zeros((len(ua), 1)), axis], axis=-1)
        norm[antiparallel] = np.linalg.norm(q[antiparallel], axis=-1, keepdims=True)
    return q / norm


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )
    return m.reshape(q.shape[:-1] + (3, 3))


def quaternion_to_cont6d(q: np.ndarray) -> np.ndarray:
    """HumanML3D's continuous 6-D rotation: the first two matrix columns, concatenated."""
    m = quaternion_to_matrix(q)
    return np.concatenate([m[..., :, 0], m[..., :, 1]], axis=-1)
