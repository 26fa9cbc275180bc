"""Motion file formats: the HumanML3D folder layout and BVH."""

from motion.formats.bvh import BVHMotion, read_bvh, write_bvh, write_bvh_from_joints
from motion.formats.humanml3d import (
    Caption,
    HumanML3DClip,
    HumanML3DReadResult,
    iter_humanml3d,
    read_humanml3d,
    write_humanml3d,
)

__all__ = [
    "BVHMotion",
    "Caption",
    "HumanML3DClip",
    "HumanML3DReadResult",
    "iter_humanml3d",
    "read_bvh",
    "read_humanml3d",
    "write_bvh",
    "write_bvh_from_joints",
    "write_humanml3d",
]
