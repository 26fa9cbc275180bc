"""SMPL-X body models (``SMPLX_<GENDER>.npz`` or ``.pkl``) read without running code from the file.

`smplx` loads a model with ``np.load(allow_pickle=True)`` (or ``pickle.load``), so a crafted
model file could run code. Here the file is read first: ``.npz`` members as arrays with
``allow_pickle=False``, except the object members real files hold (``joint2num``, ``part2num``:
dicts the body model never reads), which pass `sampaug.safe_pickle` and are left out; a ``.pkl``
through `sampaug.safe_pickle`. `smplx` then gets those arrays as a temporary ``.npz``.
"""

from __future__ import annotations

import pickle
import tempfile
import zipfile
from functools import lru_cache
from pathlib import Path
from typing import IO

import numpy as np

from motion.errors import MotionInputError
from sampaug import safe_pickle

GENDERS = ("male", "female", "neutral")
SUFFIXES = (".npz", ".pkl")  # in the order they are looked for
# What `smplx.SMPLX` reads (without face contour), e.g. SMPL-X v1.1's SMPLX_NEUTRAL.npz holds them.
REQUIRED = ("v_template", "shapedirs", "posedirs", "J_regressor", "weights", "kintree_table", "f",
            "lmk_faces_idx", "lmk_bary_coords", "hands_componentsl", "hands_componentsr", "hands_meanl",
            "hands_meanr")


def model_file(folder: Path, gender: str) -> Path:
    """``SMPLX_<GENDER>.npz`` (else ``.pkl``) in `folder` or in its ``smplx/`` (`smplx.create`'s layout)."""
    name = f"SMPLX_{gender.upper()}"
    for base in (Path(folder), Path(folder) / "smplx"):
        for suffix in SUFFIXES:
            if (base / f"{name}{suffix}").is_file():
                return base / f"{name}{suffix}"
    raise MotionInputError(folder, f"no {name}.npz or .pkl in it or in smplx/ (the SMPL-X model of a "
                           f"{gender} fit)", kind="missing_smplx_model")


def model_files(folder: Path) -> list[Path]:
    """The model file of each gender that `folder` holds."""
    found = []
    for gender in GENDERS:
        try:
            found.append(model_file(folder, gender))
        except MotionInputError:
            continue
    return found


def _holds_objects(member: IO[bytes]) -> bool:
    """Whether an .npy stream holds an object array (then a pickle follows its header)."""
    version = np.lib.format.read_magic(member)
    header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
    return header(member)[2].hasobject


def _npz_arrays(path: Path) -> dict[str, np.ndarray]:
    arrays = {}
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            with archive.open(info) as member:
                if _holds_objects(member):
                    safe_pickle.load(member)  # checked (a crafted one is refused), then left out
                    continue
            with archive.open(info) as member:
                arrays[info.filename.removesuffix(".npy")] = np.lib.format.read_array(member, allow_pickle=False)
    return arrays


def _pkl_arrays(path: Path) -> dict[str, np.ndarray]:
    with open(path, "rb") as handle:
        data = safe_pickle.load(handle)
    if not isinstance(data, dict):
        raise ValueError(f"a pickled {type(data).__name__}, expected a dict of arrays")
    return {str(k): v for k, v in data.items() if isinstance(v, np.ndarray) and not v.dtype.hasobject}


def read_model(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a SMPL-X model file (see the module docstring).

    Raises:
        MotionInputError: naming the file: it asks for a global `sampaug.safe_pickle` refuses,
            does not read, or lacks an array of `REQUIRED`.
    """
    path = Path(path)
    try:
        arrays = _npz_arrays(path) if path.suffix == ".npz" else _pkl_arrays(path)
    except safe_pickle.RefusedGlobal as error:
        raise MotionInputError(path, str(error), kind="unsafe_smplx_model") from None
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, pickle.UnpicklingError) as error:
        raise MotionInputError(path, f"not a SMPL-X model ({error})", kind="bad_smplx_model") from None
    missing = [name for name in REQUIRED if name not in arrays]
    if missing:
        raise MotionInputError(path, f"not a SMPL-X model, it lacks {', '.join(missing)}", kind="bad_smplx_model")
    return arrays


@lru_cache(maxsize=len(GENDERS))
def body_model(path: Path, gender: str, num_betas: int):
    """The `smplx` SMPL-X body (batch size 1, full hand poses) of a model file, once per process."""
    # Imported here: torch and smplx load slowly and only SMPL-X takes need them.
    import smplx

    arrays = read_model(path)
    with tempfile.TemporaryDirectory() as folder:
        clean = Path(folder) / f"SMPLX_{gender.upper()}.npz"  # smplx.create takes the model type from the name
        np.savez(clean, **arrays)
        return smplx.create(str(clean), model_type="smplx", gender=gender, ext="npz", use_pca=False,
                            num_betas=num_betas, batch_size=1)
