"""SMPL-X model files: found in both layouts, read without their object members, refused when
they would run code."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from motion.errors import MotionInputError
from sampaug.smplx_model import REQUIRED, model_file, model_files, read_model
from tests.helpers.crafted_files import crafted_smplx_model
from tests.sampaug.smplx_files import write_smplx_model


def test_model_files_are_found_in_the_folder_or_its_smplx_folder(tmp_path):
    (tmp_path / "smplx").mkdir()
    write_smplx_model(tmp_path / "SMPLX_MALE.npz")
    write_smplx_model(tmp_path / "smplx" / "SMPLX_FEMALE.npz")
    (tmp_path / "smplx" / "SMPLX_FEMALE.pkl").write_bytes(b"")  # the .npz comes first
    assert model_file(tmp_path, "male") == tmp_path / "SMPLX_MALE.npz"
    assert model_files(tmp_path) == [tmp_path / "SMPLX_MALE.npz", tmp_path / "smplx" / "SMPLX_FEMALE.npz"]
    with pytest.raises(MotionInputError, match="no SMPLX_NEUTRAL.npz or .pkl") as error:
        model_file(tmp_path, "neutral")
    assert error.value.kind == "missing_smplx_model"


def test_npz_and_pkl_models_give_their_numeric_arrays(tmp_path):
    write_smplx_model(tmp_path / "SMPLX_MALE.npz")
    arrays = read_model(tmp_path / "SMPLX_MALE.npz")
    assert set(arrays) == set(REQUIRED)  # joint2num, a pickled dict, was checked and left out
    (tmp_path / "SMPLX_MALE.pkl").write_bytes(pickle.dumps({**arrays, "joint2num": {"pelvis": 0}}, protocol=2))
    from_pickle = read_model(tmp_path / "SMPLX_MALE.pkl")
    assert set(from_pickle) == set(REQUIRED)
    np.testing.assert_array_equal(from_pickle["v_template"], arrays["v_template"])


def test_a_model_that_would_run_code_is_refused_and_runs_none(tmp_path):
    marker = tmp_path / "ran"
    path = crafted_smplx_model(tmp_path / "SMPLX_NEUTRAL.npz", marker)
    with pytest.raises(MotionInputError, match="refused: the pickle asks for posix.system") as error:
        read_model(path)
    assert error.value.kind == "unsafe_smplx_model" and str(path) in str(error.value)
    assert not marker.exists()
    np.load(path, allow_pickle=True)["joint2num"]  # what smplx itself does runs it
    assert marker.exists()


def test_broken_or_incomplete_models_are_named(tmp_path):
    (tmp_path / "SMPLX_MALE.npz").write_bytes(b"not a zip")
    np.savez(tmp_path / "SMPLX_FEMALE.npz", v_template=np.zeros((4, 3)))
    for name, message in (("SMPLX_MALE.npz", "not a SMPL-X model"), ("SMPLX_FEMALE.npz", "lacks shapedirs")):
        with pytest.raises(MotionInputError, match=message) as error:
            read_model(tmp_path / name)
        assert error.value.kind == "bad_smplx_model" and name in str(error.value)
