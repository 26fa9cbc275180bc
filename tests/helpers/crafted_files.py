"""Files from someone else that run code when unpickled naively: each would create `marker`.

A crafted checkpoint (`torch.save`), a MoSh++-like take pickle, an object-array .npy and a
SMPL-X model .npz with a pickled member; `TouchOnLoad` is the object inside each.
"""

from __future__ import annotations

import os
import pickle
import shlex
from pathlib import Path

import numpy as np
import torch


class TouchOnLoad:
    """Unpickling it runs `touch marker` through `os.system`."""

    def __init__(self, marker: Path) -> None:
        self.marker = Path(marker)

    def __reduce__(self):
        return os.system, (f"touch {shlex.quote(str(self.marker))}",)


def crafted_checkpoint(path: Path, marker: Path) -> Path:
    """A checkpoint whose config is a `TouchOnLoad`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format_version": 1, "config": TouchOnLoad(marker), "step": 0, "model": {}, "ema": {}}, path)
    return path


def crafted_take(path: Path, marker: Path) -> Path:
    """A MoSh++ stageII pickle (Python 2's protocol) whose poses are a `TouchOnLoad`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps({"mocap_framerate": 120.0, "pose_est_fullposes": TouchOnLoad(marker),
                                   "pose_est_trans": np.zeros((2, 3)), "shape_est_betas": np.zeros(16)}, protocol=2))
    return path


def crafted_npy(path: Path, marker: Path) -> Path:
    """An object-array .npy (e.g. a `generate` folder's motion.npy) holding a `TouchOnLoad`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, np.array([TouchOnLoad(marker)], dtype=object), allow_pickle=True)
    return path


def crafted_smplx_model(path: Path, marker: Path) -> Path:
    """A SMPL-X model .npz whose `joint2num` member (a pickled dict in real files) is a `TouchOnLoad`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, v_template=np.zeros((4, 3)), joint2num=np.array(TouchOnLoad(marker), dtype=object))
    return path
