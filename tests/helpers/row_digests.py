"""Content digests of a built dataset's rows, independent of how the columns are typed.

Used to show that a change which renames or retypes columns (a schema version bump) keeps the
row contents: every column of every table, rows in key order, values as their numbers or
strings. Needs only pyarrow and numpy, so the same code digests builds of any version.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

Row = dict[str, Any]
# Digests of the test builds (tests/loco3dfront/test_build.py, tests/sampaug/test_build.py) made
# with schema 1.0, the version before the 2.0 renames. The pairs, interactions and rejects were
# regenerated when the splits changed to HumanML3D's split files and TeSMo's SAMP test takes
# (same views, same configs); rooms and chairs are still the 1.0 build's.
SCHEMA_1_0 = Path(__file__).parent.parent / "fixtures" / "rows_schema_1_0.json"


def without_paths(text: str) -> str:
    """`text` with absolute paths' folders replaced (rejects' details name temporary folders)."""
    return re.sub(r"/[^\s'\"]*/", "<dir>/", text)


def rejects_view(row: Row) -> Row:
    """A rejects row with the folders in its details removed."""
    return {**row, "details": without_paths(row["details"])}


def table_rows(dataset_dir: Path, table: str) -> list[Row]:
    """Every row of `<dataset_dir>/<table>/*.parquet`, in file order."""
    rows: list[Row] = []
    for path in sorted((Path(dataset_dir) / table).glob("*.parquet")):
        rows += pq.read_table(path).to_pylist()
    return rows


def _value_bytes(value: Any, type_: pa.DataType) -> bytes:
    if pa.types.is_list(type_) or pa.types.is_fixed_size_list(type_):
        item = type_.value_type
        if pa.types.is_floating(item) or pa.types.is_integer(item):
            return np.asarray(value, dtype=item.to_pandas_dtype()).tobytes()
    return json.dumps(value, sort_keys=True).encode()


def column_digests(rows: list[Row], types: Mapping[str, pa.DataType], key: Callable[[Row], Any]) -> dict[str, str]:
    """sha256 of each column's values over `rows` sorted by `key`."""
    ordered = sorted(rows, key=key)
    digests = {}
    for name, type_ in types.items():
        digest = hashlib.sha256()
        for row in ordered:
            digest.update(_value_bytes(row[name], type_))
        digests[name] = digest.hexdigest()
    return digests


def dataset_digests(dataset_dir: Path, keys: Mapping[str, Callable[[Row], Any]],
                    views: Mapping[str, Callable[[Row], Row]] | None = None) -> dict[str, dict[str, str]]:
    """{table: {column: digest}} for the tables of `keys` (table -> row sort key); `views`
    (table -> row function) turns a row into the form to compare (e.g. old column names)."""
    result = {}
    for table, key in keys.items():
        rows = table_rows(dataset_dir, table)
        view = (views or {}).get(table)
        if view is not None:
            rows = [view(row) for row in rows]
        schema = pq.read_schema(sorted((Path(dataset_dir) / table).glob("*.parquet"))[0])
        types = {name: schema.field(name).type for name in schema.names if not rows or name in rows[0]}
        if view is not None and rows:
            types = {name: _type_of(name, rows[0][name], schema) for name in rows[0]}
        result[table] = column_digests(rows, types, key)
    return result


def _type_of(name: str, value: Any, schema: pa.Schema) -> pa.DataType:
    if name in schema.names:
        return schema.field(name).type
    if isinstance(value, list) and value and isinstance(value[0], float):
        return pa.list_(pa.float32())
    return pa.string()
