"""Typed table schemas: each column's name, dtype, shape and doc, and their Arrow form.

Arrays are stored row-major. A column whose shape is fully fixed (e.g. a 4 x 4 matrix) is an
Arrow fixed-size list; one whose shape names another column (`("num_frames", 22, 3)`: as many
frames as the row's `num_frames`) or has an unknown length (`None`) is a variable list. Every
field carries its doc and shape in the Arrow field metadata (`doc`, `shape` as JSON), so pandas,
pyarrow and HF `datasets` users can reshape a row from the file alone:

    shape = json.loads(pq.read_schema(path).field("joints_world").metadata[b"shape"])
    joints = row["joints_world"].reshape([row[d] if isinstance(d, str) else d for d in shape])

Each file's schema metadata holds the contract version, the dataset and the table name.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa

# "<major>.<minor>": a minor version adds columns, a major one renames, removes or changes them.
# 2.0: pairs start_pose/goal_pose -> start_root/goal_root; interactions object_id -> model_id,
# start_pose -> start_interaction, goal_pelvis ([x, y, z, sin, cos]) -> goal_root (the root
# layout, as in pairs) and start_root added; chairs object_id -> model_id; fixed-shape columns
# as fixed-size lists; doc and shape in every field's metadata.
# 2.1: body_samples and interaction_samples add joints_network (the network's own joints beside
# the output body on the skeleton).
SCHEMA_VERSION = "2.1"

META_SCHEMA_VERSION = b"tesmo.schema_version"
META_DATASET = b"tesmo.dataset"
META_TABLE = b"tesmo.table"
FIELD_DOC = b"doc"
FIELD_SHAPE = b"shape"

Dim = int | str | None


@dataclass(frozen=True)
class Column:
    """One column of a table.

    Args:
        name: column name.
        dtype: the value type of a scalar column, or the element type of an array column.
        doc: what the column holds, with units and frames.
        shape: None for a scalar (or a plain list such as captions, given as `dtype`); else the
            array's dimensions, row-major: an int, the name of an integer column of the same
            row, or None for a length known only from the stored list.
    """

    name: str
    dtype: pa.DataType
    doc: str
    shape: tuple[Dim, ...] | None = None

    @property
    def fixed_size(self) -> int | None:
        """Values per row when every dimension is an int, else None."""
        if self.shape is None or not all(isinstance(d, int) for d in self.shape):
            return None
        return math.prod(self.shape)

    @property
    def arrow_type(self) -> pa.DataType:
        if self.shape is None:
            return self.dtype
        size = self.fixed_size
        return pa.list_(self.dtype, size) if size is not None else pa.list_(self.dtype)

    def field(self) -> pa.Field:
        """The Arrow field with the doc (and shape) in its metadata."""
        metadata = {FIELD_DOC: self.doc.encode()}
        if self.shape is not None:
            metadata[FIELD_SHAPE] = json.dumps(list(self.shape)).encode()
        return pa.field(self.name, self.arrow_type, metadata=metadata)

    def resolve_shape(self, row: Mapping[str, Any]) -> tuple[int, ...]:
        """The array shape of one row (named dimensions read from the row, None as -1)."""
        if self.shape is None:
            raise ValueError(f"column {self.name!r} is not an array")
        return tuple(int(row[d]) if isinstance(d, str) else (-1 if d is None else d) for d in self.shape)

    def shape_text(self) -> str:
        """The shape as documentation writes it, e.g. `num_frames x 22 x 3`."""
        if self.shape is None:
            return ""
        return " x ".join("?" if d is None else str(d) for d in self.shape)


@dataclass(frozen=True)
class TableSchema:
    """A table of a dataset: its columns in storage order, what one row is, which columns name it
    (`key`: unique per row, except in rejects tables, where an item may repeat) and the contract
    version its columns last changed in (`since`: files of it or a later minor version read)."""

    dataset: str
    name: str
    doc: str
    columns: tuple[Column, ...]
    key: tuple[str, ...] = ()
    since: str = "2.0"

    def __post_init__(self) -> None:
        names = [c.name for c in self.columns]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.dataset}.{self.name}: repeated column names")
        if any(name not in names for name in self.key):
            raise ValueError(f"{self.dataset}.{self.name}: key {self.key} names an unknown column")
        for column in self.columns:
            for dim in column.shape or ():
                if isinstance(dim, str) and dim not in names:
                    raise ValueError(f"{self.dataset}.{self.name}.{column.name}: shape names unknown column {dim!r}")

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.columns]

    @property
    def docs(self) -> dict[str, str]:
        return {c.name: c.doc for c in self.columns}

    def column(self, name: str) -> Column:
        for column in self.columns:
            if column.name == name:
                return column
        raise KeyError(f"{self.dataset}.{self.name} has no column {name!r} (has {self.names})")

    def arrow(self, version: str = SCHEMA_VERSION) -> pa.Schema:
        """The Arrow schema written into every file of this table."""
        return pa.schema(
            [c.field() for c in self.columns],
            metadata={META_SCHEMA_VERSION: version.encode(), META_DATASET: self.dataset.encode(),
                      META_TABLE: self.name.encode()},
        )

    def array(self, row: Mapping[str, Any], name: str) -> np.ndarray:
        """Column `name` of one row (as `Table.to_pylist` gives it) as an array of its shape."""
        column = self.column(name)
        return np.asarray(row[name], dtype=column.dtype.to_pandas_dtype()).reshape(column.resolve_shape(row))


def version_tuple(version: str) -> tuple[int, int]:
    """`"2.0"` -> (2, 0); ValueError on anything else."""
    try:
        major, minor = str(version).split(".")
        return int(major), int(minor)
    except ValueError:
        raise ValueError(f"schema version {version!r} is not '<major>.<minor>'") from None


def version_accepted(found: str, expected: str = SCHEMA_VERSION) -> bool:
    """A reader of `expected` reads data of the same major version and at least its minor one
    (older data lacks columns the reader may need; a newer minor only adds columns)."""
    try:
        major, minor = version_tuple(found)
    except ValueError:
        return False
    want_major, want_minor = version_tuple(expected)
    return major == want_major and minor >= want_minor
