"""SAMP sitting takes as 22 SMPL joints at 20 fps: BVH files and MoSh++ SMPL-X pickles.

SAMP ships each take twice: a BVH (read by `motion.formats.bvh`) and a MoSh++ fit
``<seq>_stageII.pkl`` (``mocap_framerate``, ``pose_est_fullposes`` (T, 165) axis-angle,
``pose_est_trans`` (T, 3), ``shape_est_betas``). The pickles live in the Vicon room's frame,
z up, floor at z = 0, as AMASS and every public SAMP converter read them (e.g. ProtoMotions'
and HITR's use the translation as z-up unchanged); they are turned y up by a -90 degree
rotation about x, the same one the BVH reader applies to z-up files. They and the SMPL-X model
files are read by `sampaug.safe_pickle` and `sampaug.smplx_model`: no code from a file runs.

Floor: the sources already stand on y = 0, so nothing is shifted unless the estimated floor
(a low percentile of each frame's lowest joint, less the toe joint's height above the ground)
is off by more than `FLOOR_TOLERANCE`; then the take is moved onto y = 0 and
`Take.floor_shift` records by how much.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motion.errors import MotionInputError
from motion.formats.bvh import read_bvh
from motion.resample import resample_positions
from motion.skeleton import NUM_JOINTS
from sampaug import safe_pickle
from sampaug.smplx_model import body_model, model_file

PICKLE_SUFFIX = "_stageII.pkl"
TOE_HEIGHT = 0.02  # the toe joint of a flat foot above the floor (m)
FLOOR_PERCENTILE = 5.0
FLOOR_TOLERANCE = 0.05  # m
_SMPLX_BATCH = 2048
_Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # (x, z, -y)


@dataclass(frozen=True)
class Take:
    """One sitting take.

    Attributes:
        take_id: file stem without "_stageII" (e.g. "sit000", "chair_mo001").
        joints: (T, 22, 3) float64 world metres, y up, floor y = 0, at `fps`.
        fps: frame rate of `joints`.
        source: the file it was read from.
        floor_shift: metres added to y to put the floor at 0 (0 when it already was).
    """

    take_id: str
    joints: np.ndarray = field(compare=False, repr=False)
    fps: float
    source: Path
    floor_shift: float = 0.0


def take_id_of(path: Path) -> str:
    """The take id of a file: its stem without "_stageII"."""
    name = Path(path).name
    return name[: -len(PICKLE_SUFFIX)] if name.endswith(PICKLE_SUFFIX) else Path(name).stem


def find_takes(samp_dir: Path) -> list[Path]:
    """The ``*.bvh`` and ``*_stageII.pkl`` files under a folder (recursively), sorted."""
    samp_dir = Path(samp_dir)
    if not samp_dir.is_dir():
        raise MotionInputError(samp_dir, "SAMP folder not found", kind="missing")
    return sorted(p for p in samp_dir.rglob("*") if p.is_file() and (
        p.suffix == ".bvh" or p.name.endswith(PICKLE_SUFFIX)))


def floor_height(joints: np.ndarray) -> float:
    """Estimated floor height (y) under a take: where its lowest joints usually are, less the
    toe joint's height above the ground."""
    return float(np.percentile(joints[..., 1].min(axis=1), FLOOR_PERCENTILE)) - TOE_HEIGHT


def _ground(joints: np.ndarray) -> tuple[np.ndarray, float]:
    floor = floor_height(joints)
    if abs(floor) <= FLOOR_TOLERANCE:
        return joints, 0.0
    shifted = joints.copy()
    shifted[..., 1] -= floor
    return shifted, -floor


def read_take(path: Path, smplx_model: Path | None = None, fps: float = 20.0) -> Take:
    """Read a BVH or MoSh++ SMPL-X pickle take as 22 joints, y up, floor at 0, at `fps`.

    Args:
        path: a ``.bvh`` or ``<seq>_stageII.pkl`` file.
        smplx_model: the SMPL-X model folder (``SMPLX_<GENDER>.npz`` in it or in its ``smplx/``,
            read by `sampaug.smplx_model`); pickles need it.
        fps: wanted frame rate.

    Raises:
        MotionInputError: unreadable, malformed or refused file (`sampaug.safe_pickle`), or a
            pickle without `smplx_model` or its gender's model file.
    """
    path = Path(path)
    if path.name.endswith(PICKLE_SUFFIX):
        joints, source_fps = _read_pickle(path, smplx_model)
        joints = resample_positions(joints, source_fps, fps)
    elif path.suffix == ".bvh":
        joints = read_bvh(path, fps).joints
    else:
        raise MotionInputError(path, f"not a SAMP take: expected .bvh or *{PICKLE_SUFFIX}",
                               kind="unknown_format")
    joints, shift = _ground(joints)
    return Take(take_id_of(path), joints, float(fps), path, shift)


def _read_pickle(path: Path, smplx_model: Path | None) -> tuple[np.ndarray, float]:
    """(T, 22, 3) y-up joints at the file's rate, and that rate."""
    if smplx_model is None:
        raise MotionInputError(path, "SMPL-X pickle: pass --smplx-model DIR (the SMPL-X model "
                               "folder) to turn it into joints", kind="needs_smplx_model")
    try:
        with open(path, "rb") as handle:
            data = safe_pickle.load(handle)
        fps = float(data["mocap_framerate"])
        poses = np.asarray(data["pose_est_fullposes"], dtype=np.float64)
        trans = np.asarray(data["pose_est_trans"], dtype=np.float64)
        betas = np.asarray(data["shape_est_betas"], dtype=np.float64).ravel()
    except safe_pickle.RefusedGlobal as error:
        raise MotionInputError(path, str(error), kind="unsafe_pickle") from None
    except (OSError, pickle.UnpicklingError, EOFError) as error:
        raise MotionInputError(path, f"cannot unpickle: {error}", kind="corrupt_pickle") from None
    except (KeyError, TypeError, ValueError) as error:
        raise MotionInputError(path, f"not a MoSh++ stageII pickle: {error!r}",
                               kind="bad_pickle") from None
    if poses.ndim != 2 or poses.shape[1] != 165 or trans.shape != (len(poses), 3) or len(poses) < 2:
        raise MotionInputError(path, f"pose_est_fullposes {poses.shape} and pose_est_trans "
                               f"{trans.shape} do not describe the same >= 2 frames",
                               kind="bad_pickle")
    if not (np.isfinite(poses).all() and np.isfinite(trans).all() and fps > 0):
        raise MotionInputError(path, "non-finite poses or frame rate", kind="bad_pickle")
    gender = _gender(data)
    joints = _smplx_joints(Path(smplx_model), gender, poses, trans, betas)
    return joints @ _Z_UP_TO_Y_UP.T, fps


def _gender(data: dict) -> str:
    """The fit's gender where the pickle says it (top level or MoSh++'s settings), else neutral."""
    settings = data.get("ps")
    gender = data.get("gender") or (settings.get("gender") if isinstance(settings, dict) else None)
    gender = gender.decode() if isinstance(gender, bytes) else gender
    return gender if gender in ("male", "female", "neutral") else "neutral"


def _smplx_joints(model: Path, gender: str, poses: np.ndarray, trans: np.ndarray,
                  betas: np.ndarray) -> np.ndarray:
    """The 22 body joints (z up) of the SMPL-X fit, in batches."""
    # Imported here: torch loads slowly and only pickles need it.
    import torch

    body = body_model(model_file(model, gender), gender, min(len(betas), 16))
    # A model with fewer shape components (SMPL-X v1.0: 10) takes fewer betas.
    shape = torch.as_tensor(betas[None, :body.num_betas], dtype=torch.float32)
    out = []
    with torch.no_grad():
        for start in range(0, len(poses), _SMPLX_BATCH):
            pose = torch.as_tensor(poses[start : start + _SMPLX_BATCH], dtype=torch.float32)
            n = len(pose)
            # Every input is given per frame: the model's own defaults have batch size 1.
            result = body(
                global_orient=pose[:, :3], body_pose=pose[:, 3:66], jaw_pose=pose[:, 66:69],
                leye_pose=pose[:, 69:72], reye_pose=pose[:, 72:75],
                left_hand_pose=pose[:, 75:120], right_hand_pose=pose[:, 120:165],
                betas=shape.expand(n, -1), expression=torch.zeros(n, body.num_expression_coeffs),
                transl=torch.as_tensor(trans[start : start + n], dtype=torch.float32),
            )
            out.append(result.joints[:, :NUM_JOINTS].double().numpy())
    return np.concatenate(out)
