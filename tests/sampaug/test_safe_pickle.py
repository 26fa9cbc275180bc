"""The restricted unpickler: what MoSh++ and SMPL-X files hold loads (Python 2 pickles too),
anything else is refused by name and runs nothing."""

from __future__ import annotations

import io
import pickle
import struct
from collections import OrderedDict

import numpy as np
import pytest

from sampaug.safe_pickle import RefusedGlobal, load
from tests.helpers.crafted_files import TouchOnLoad


def _load(data: bytes):
    return load(io.BytesIO(data))


def _py2_dtype(name: str) -> bytes:
    return (b"cnumpy\ndtype\nU" + bytes([len(name)]) + name.encode() + b"K\x00K\x01\x87R"
            + b"(K\x03U\x01<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb")


def _python2_pickle(arrays: dict[str, np.ndarray], rate: float) -> bytes:
    """What Python 2's numpy 1.x writes (protocol 2): numpy.core globals, raw data as byte strings
    (which Python 3 reads back as latin-1 text), `mocap_framerate` a numpy float64 scalar."""
    out = b"\x80\x02}("
    for key, array in arrays.items():
        raw = np.ascontiguousarray(array, "<f8").tobytes()
        out += (b"U" + bytes([len(key)]) + key.encode()
                + b"cnumpy.core.multiarray\n_reconstruct\ncnumpy\nndarray\nK\x00\x85U\x01b\x87R"
                + b"(K\x01(" + b"".join(b"K" + bytes([n]) for n in array.shape) + b"t" + _py2_dtype("f8")
                + b"\x89T" + struct.pack("<I", len(raw)) + raw + b"tb")
    raw = struct.pack("<d", rate)
    out += (b"U\x0fmocap_frameratecnumpy.core.multiarray\nscalar\n" + _py2_dtype("f8")
            + b"U" + bytes([len(raw)]) + raw + b"\x86R")
    return out + b"u."


def test_python2_mosh_pickles_load():
    poses, trans = np.arange(10.0).reshape(2, 5), np.array([[0.0, 1.5, 2.0]])
    data = _load(_python2_pickle({"pose_est_fullposes": poses, "pose_est_trans": trans}, 120.0))
    np.testing.assert_array_equal(data["pose_est_fullposes"], poses)
    np.testing.assert_array_equal(data["pose_est_trans"], trans)
    assert data["mocap_framerate"] == 120.0 and isinstance(data["mocap_framerate"], np.float64)


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_numpy_and_builtin_content_round_trips(protocol):
    fortran = np.asfortranarray(np.arange(6.0).reshape(2, 3))
    data = {"rate": np.float64(120.0), "poses": np.arange(12.0).reshape(3, 4), "fortran": fortran,
            "big_endian": np.arange(3, dtype=">f4"), "names": np.array(["ab", "c"]), "flag": np.bool_(True),
            "ps": OrderedDict(gender=b"male", values=[1, 2.5, None, True], pair=(1, 2), ids={3, 4}),
            "joint2num": np.array({"pelvis": 0, "inner": np.ones(2)}, dtype=object), "empty": b"", "z": 1 + 2j,
            "dtype": np.dtype(">i4")}
    loaded = _load(pickle.dumps(data, protocol=protocol))
    assert loaded.keys() == data.keys() and loaded["ps"] == data["ps"] and isinstance(loaded["ps"], OrderedDict)
    for key in ("rate", "poses", "fortran", "big_endian", "names", "flag"):
        assert loaded[key].dtype == data[key].dtype
        np.testing.assert_array_equal(loaded[key], data[key])
    assert loaded["fortran"].flags.f_contiguous and loaded["poses"].flags.writeable
    inner = loaded["joint2num"].item()
    assert inner["pelvis"] == 0 and np.array_equal(inner["inner"], np.ones(2))
    assert (loaded["empty"], loaded["z"], loaded["dtype"]) == (b"", 1 + 2j, np.dtype(">i4"))


@pytest.mark.parametrize("protocol", [0, 2, pickle.HIGHEST_PROTOCOL])
def test_any_other_global_is_refused_by_name_and_runs_nothing(tmp_path, protocol):
    marker = tmp_path / "ran"
    for crafted in (TouchOnLoad(marker), {"ps": [TouchOnLoad(marker)]}, np.array([TouchOnLoad(marker)], dtype=object)):
        with pytest.raises(RefusedGlobal, match="posix.system") as error:
            _load(pickle.dumps(crafted, protocol=protocol))
        assert error.value.name == "posix.system"
    assert not marker.exists()
    pickle.loads(pickle.dumps(TouchOnLoad(marker), protocol=protocol))  # the plain unpickler runs it
    assert marker.exists()


class _Reduced:
    """Pickles as `function(*args)`."""

    def __init__(self, function, *args) -> None:
        self.function, self.args = function, args

    def __reduce__(self):
        return self.function, self.args


@pytest.mark.parametrize("data", [
    pickle.dumps(_Reduced(np.ndarray, (1,), np.dtype("O"), b"\x41" * 8), protocol=2),  # bytes as a pointer
    pickle.dumps(np.zeros(2), protocol=2).replace(b"f8", b"O8"),  # an object array of raw bytes
    pickle.dumps(np.zeros(2, dtype="f8,i4"), protocol=2),  # structured dtypes are not read
    pickle.dumps(_Reduced(getattr, OrderedDict, "fromkeys"), protocol=2),
    b"not a pickle",
    pickle.dumps(np.zeros(3))[:-5],
], ids=["ndarray-from-bytes", "object-array-of-bytes", "structured", "getattr", "foreign", "truncated"])
def test_numpy_constructions_beyond_plain_arrays_and_broken_bytes_are_refused(data):
    with pytest.raises(pickle.UnpicklingError):
        _load(data)
