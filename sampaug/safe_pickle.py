"""A restricted unpickler for the pickles SAMP and SMPL-X ship (MoSh++ fits, body model files).

A pickle names the functions that rebuild its objects, and `pickle.load` calls whatever it
names, so a pickle from someone else can run any code. These files hold builtin containers and
scalars and numpy arrays, so only those globals are admitted; any other is refused with
`RefusedGlobal`, which names it.

numpy's own reconstruction is not called either: `ndarray(shape, dtype, buffer)` reads raw
bytes as object pointers, and a pickled dtype carries its own flags (whether it holds objects),
so a crafted dtype could make numpy treat bytes of the file as pointers. Arrays and scalars are
rebuilt here from their raw bytes, with dtypes made from their names (object arrays from their
pickled items, which pass the same checks); structured dtypes are refused.

Python 2 pickles load too: their byte strings come back as latin-1 text (numpy's raw data too),
which is encoded back to bytes.
"""

from __future__ import annotations

import builtins
import codecs
import pickle
from collections import OrderedDict
from typing import Any, BinaryIO

import numpy as np

_BUILTINS = {name: getattr(builtins, name) for name in ("set", "frozenset", "complex", "bytes", "bytearray")}


class RefusedGlobal(pickle.UnpicklingError):
    """The pickle asks for a global that these files never hold (`name`: module.qualname)."""

    def __init__(self, name: str) -> None:
        super().__init__(f"refused: the pickle asks for {name}, which these files never hold (a file from "
                         "someone else may run code this way)")
        self.name = name


class _NdarrayClass:
    """Stands for `numpy.ndarray`, which the pickle only passes to `_reconstruct`."""


class _DType:
    """A pickled `numpy.dtype`: its name and (after BUILD) byte order."""

    def __init__(self, spec: Any, align: bool = False, copy: bool = True) -> None:
        if not isinstance(spec, str):
            raise pickle.UnpicklingError(f"dtype {spec!r}: not a dtype name")
        self.dtype = np.dtype(spec)
        if self.dtype.fields is not None or self.dtype.subdtype is not None:
            raise pickle.UnpicklingError(f"dtype {spec!r}: structured or sub-array dtypes are not read")

    def __setstate__(self, state: tuple) -> None:
        if not isinstance(state, tuple) or len(state) < 5 or any(part is not None for part in state[2:5]):
            raise pickle.UnpicklingError("structured or sub-array dtypes are not read")
        if state[1] in ("<", ">"):
            self.dtype = self.dtype.newbyteorder(state[1])


def _raw(data: Any) -> bytes:
    if isinstance(data, str):  # a Python 2 byte string, read as latin-1
        return data.encode("latin-1")
    if isinstance(data, (bytes, bytearray)):
        return bytes(data)
    raise pickle.UnpicklingError(f"array data of type {type(data).__name__}")


def _array(shape: Any, dtype: Any, fortran: bool, data: Any) -> np.ndarray:
    if not isinstance(dtype, _DType) or not isinstance(shape, tuple) or not all(
            isinstance(n, int) and n >= 0 for n in shape):
        raise pickle.UnpicklingError("malformed numpy array")
    order = "F" if fortran else "C"
    if dtype.dtype.hasobject:
        if not isinstance(data, list):
            raise pickle.UnpicklingError("object array without its items")
        array = np.empty(len(data), dtype=object)
        for index, item in enumerate(data):
            array[index] = _arrays(item)
        return array.reshape(shape, order=order)
    return np.frombuffer(_raw(data), dtype.dtype).reshape(shape, order=order).copy(order=order)


class _ArrayState:
    """A pickled `ndarray` before BUILD hands it its state; `array` after."""

    array: np.ndarray

    def __setstate__(self, state: tuple) -> None:
        if not isinstance(state, tuple) or len(state) not in (4, 5):
            raise pickle.UnpicklingError("malformed numpy array state")
        self.array = _array(*state[-4:])


def _reconstruct(subtype: Any, shape: Any, typecode: Any) -> _ArrayState:
    if subtype is not _NdarrayClass:
        raise pickle.UnpicklingError("only plain numpy arrays are read")
    return _ArrayState()


def _frombuffer(data: Any, dtype: Any, shape: Any, order: str) -> np.ndarray:
    return _array(tuple(shape), dtype, order == "F", data)


def _scalar(dtype: Any, data: Any) -> Any:
    if not isinstance(dtype, _DType):
        raise pickle.UnpicklingError("malformed numpy scalar")
    if dtype.dtype.hasobject:
        return data
    raw = _raw(data)
    if len(raw) != dtype.dtype.itemsize:
        raise pickle.UnpicklingError("numpy scalar of the wrong size")
    return np.frombuffer(raw, dtype.dtype)[0]


def _latin1(text: str, encoding: str = "utf-8") -> bytes:
    """`_codecs.encode` as Python 3 writes bytes into protocol-2 pickles (latin-1 only)."""
    if codecs.lookup(encoding).name != "iso8859-1":
        raise pickle.UnpicklingError(f"_codecs.encode to {encoding!r}")
    return text.encode("latin-1")


_ADMITTED: dict[tuple[str, str], Any] = {
    **{(module, name): value for module in ("builtins", "__builtin__") for name, value in _BUILTINS.items()},
    ("collections", "OrderedDict"): OrderedDict,
    ("_codecs", "encode"): _latin1,
    ("numpy", "ndarray"): _NdarrayClass,
    ("numpy", "dtype"): _DType,
    **{(f"numpy.{core}.multiarray", name): value for core in ("core", "_core")
       for name, value in (("_reconstruct", _reconstruct), ("scalar", _scalar))},
    **{(f"numpy.{core}.numeric", "_frombuffer"): _frombuffer for core in ("core", "_core")},
}


class SafeUnpickler(pickle.Unpickler):
    """`pickle.Unpickler` that admits only `_ADMITTED` (see the module docstring)."""

    def find_class(self, module: str, name: str) -> Any:
        try:
            return _ADMITTED[module, name]
        except KeyError:
            raise RefusedGlobal(f"{module}.{name}") from None


def _arrays(value: Any) -> Any:
    """`value` with each `_ArrayState` and `_DType` replaced by its array or dtype, in containers too."""
    if isinstance(value, _ArrayState):
        return value.array
    if isinstance(value, _DType):
        return value.dtype
    if isinstance(value, dict):
        return type(value)((_arrays(k), _arrays(v)) for k, v in value.items())
    if isinstance(value, (list, tuple, set, frozenset)):
        return type(value)(_arrays(item) for item in value)
    return value


def load(handle: BinaryIO) -> Any:
    """Unpickle one object from `handle` (see the module docstring).

    Raises:
        RefusedGlobal: the pickle asks for another global.
        pickle.UnpicklingError: a malformed pickle or numpy object.
    """
    try:
        return _arrays(SafeUnpickler(handle, encoding="latin1").load())
    except (TypeError, ValueError, AttributeError, IndexError, KeyError, LookupError, RecursionError) as error:
        raise pickle.UnpicklingError(f"malformed pickle ({type(error).__name__}: {error})") from None
