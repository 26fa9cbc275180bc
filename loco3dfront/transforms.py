"""3D-FRONT child transforms: world = T(pos) R(rot) S(scale), `rot` a quaternion [x, y, z, w]."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

def to_world_matrix(
    pos: Sequence[float], rot_xyzw: Sequence[float], scale: Sequence[float]
) -> np.ndarray:
    """The (4, 4) float64 matrix T(pos) R(rot) S(scale); raises ValueError on bad values."""
    pos_a = np.asarray(pos, dtype=np.float64)
    rot_a = np.asarray(rot_xyzw, dtype=np.float64)
    scale_a = np.asarray(scale, dtype=np.float64)
    if pos_a.shape != (3,) or rot_a.shape != (4,) or scale_a.shape != (3,):
        raise ValueError(f"pos/rot/scale must have 3/4/3 values, got {pos_a.shape}/{rot_a.shape}/{scale_a.shape}")
    if not (np.isfinite(pos_a).all() and np.isfinite(rot_a).all() and np.isfinite(scale_a).all()):
        raise ValueError("non-finite pos/rot/scale")
    if np.linalg.norm(rot_a) < 1e-8:
        raise ValueError(f"zero rotation quaternion {rot_xyzw}")
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_quat(rot_a).as_matrix() * scale_a[None, :]
    matrix[:3, 3] = pos_a
    return matrix


def yaw_quaternion(angle: float) -> list[float]:
    """The [x, y, z, w] quaternion of a rotation by `angle` radians about +y."""
    return [0.0, float(np.sin(angle / 2.0)), 0.0, float(np.cos(angle / 2.0))]
