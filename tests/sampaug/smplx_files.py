"""A SMPL-X-shaped model file for the tests (`smplx` poses it like a real one)."""

from __future__ import annotations

import numpy as np

from motion.skeleton import target_skeleton_positions

SMPLX_VERTICES = 9930  # smplx's extra joints (feet, hands, face) are vertices up to 9929


def rest_z_up() -> np.ndarray:
    """The target skeleton's joints, pelvis at the origin, z up (SMPL-X's frame in SAMP)."""
    rest = target_skeleton_positions() - target_skeleton_positions()[0]
    return np.stack([rest[:, 0], -rest[:, 2], rest[:, 1]], axis=1)


def write_smplx_model(path, vertices: int = 4) -> None:
    """A SMPL-X-shaped model file: each joint is one vertex (the first 22 the rest skeleton), 10
    shape and 10 expression components, no pose correctives, and a pickled `joint2num` dict as
    real files hold."""
    template = np.zeros((vertices, 3))
    template[:22] = rest_z_up()[:vertices]
    np.savez_compressed(
        path, v_template=template, shapedirs=np.zeros((vertices, 3, 20)),
        posedirs=np.zeros((vertices, 3, 54 * 9), np.float32), J_regressor=np.eye(55, vertices),
        weights=np.tile(np.eye(1, 55), (vertices, 1)),
        kintree_table=np.stack([np.arange(-1, 54), np.arange(55)]).astype(np.int64), f=np.array([[0, 1, 2]]),
        lmk_faces_idx=np.zeros(1, np.int64), lmk_bary_coords=np.full((1, 3), 1 / 3),
        hands_componentsl=np.eye(45), hands_componentsr=np.eye(45), hands_meanl=np.zeros(45),
        hands_meanr=np.zeros(45), joint2num=np.array({"pelvis": 0}, dtype=object))
