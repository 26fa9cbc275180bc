"""Parquet files of the contract's tables: the deterministic writer and the checked reader.

Writing is byte-deterministic: fixed zstd level, fixed row-group size, the table's schema (with
its metadata) in every file, no timestamps or random ids, and an atomic move into place. Reading
checks the file's contract version and column types against the table's schema and names the
file in every error.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from contract.atomic import atomic_file, atomic_write_bytes, sha256_bytes, sha256_file
from contract.errors import DatasetError, SchemaVersionError
from contract.schema import (
    META_SCHEMA_VERSION,
    TableSchema,
    version_accepted,
)

ROW_GROUP_SIZE = 256
COMPRESSION = "zstd"
COMPRESSION_LEVEL = 3

Rows = pa.Table | Mapping[str, Any] | list[Mapping[str, Any]] | None


def conform_table(data: Rows, table: TableSchema, where: str) -> pa.Table:
    """`data` (a Table, a `{column: values}` mapping, a list of `{column: value}` rows, or None for
    no rows) as a Table of exactly `table`'s Arrow schema.

    Array values may be numpy arrays of any shape; they are stored flattened row-major (a
    `(T, 22, 3)` array becomes `T*66` values).

    Raises DatasetError naming `where` on missing or unexpected columns or a failed cast.
    """
    schema = table.arrow()
    if data is None:
        return schema.empty_table()
    if isinstance(data, list):
        odd = next((set(row) for row in data if set(row) != set(schema.names)), None)
        if odd is not None:
            raise DatasetError(f"{where}: a row's columns differ from the schema: missing "
                               f"{sorted(set(schema.names) - odd)}, unexpected {sorted(odd - set(schema.names))}")
        data = {name: [row[name] for row in data] for name in schema.names}
    names = data.column_names if isinstance(data, pa.Table) else list(data)
    missing = [n for n in schema.names if n not in names]
    unexpected = [n for n in names if n not in schema.names]
    if missing or unexpected:
        raise DatasetError(f"{where}: columns differ from the schema: missing {missing}, unexpected {unexpected}")
    try:
        if isinstance(data, pa.Table):
            return data.select(schema.names).cast(schema)
        columns = {f.name: _flatten_arrays(data[f.name], f.type) for f in schema}
        return pa.Table.from_pydict(columns, schema=schema)
    except (pa.ArrowInvalid, pa.ArrowTypeError, pa.ArrowNotImplementedError) as exc:
        raise DatasetError(f"{where}: does not fit the schema: {exc}") from exc


def _flatten_arrays(values: Any, type_: pa.DataType) -> Any:
    is_list = pa.types.is_list(type_) or pa.types.is_large_list(type_) or pa.types.is_fixed_size_list(type_)
    if not is_list or isinstance(values, (pa.Array, pa.ChunkedArray)):
        return values
    flat = [np.ravel(v) if isinstance(v, np.ndarray) else v for v in values]
    if pa.types.is_list(type_) and pa.types.is_floating(type_.value_type) and flat and all(
            isinstance(v, np.ndarray) and v.dtype.kind == "f" for v in flat):
        # One buffer for the whole column: converting array by array is most of a pairs
        # shard's conversion time. Float rounding is the same as pyarrow's cast.
        offsets = np.concatenate([[0], np.cumsum([len(v) for v in flat])]).astype(np.int32)
        data = np.concatenate(flat).astype(type_.value_type.to_pandas_dtype(), copy=False)
        return pa.ListArray.from_arrays(pa.array(offsets), pa.array(data), type=type_)
    return flat


def _writer_options() -> dict[str, Any]:
    # No dictionary encoding: the big float-list columns never repeat, and trying costs about
    # 40% of the write time of a pairs shard.
    return dict(compression=COMPRESSION, compression_level=COMPRESSION_LEVEL, use_dictionary=False,
                write_statistics=True, store_schema=True)


def parquet_bytes(table: pa.Table) -> bytes:
    """The table serialised with the fixed, deterministic writer settings."""
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, row_group_size=ROW_GROUP_SIZE, **_writer_options())
    return sink.getvalue().to_pybytes()


class TableFileWriter:
    """One table file written as its rows arrive, a row group (`ROW_GROUP_SIZE` rows) at a time,
    so that a shard never holds more than a row group of rows; the bytes are those of
    `write_table_file` on all the rows at once (the same row groups).

    Use as a context manager: the file is written to a temporary name and moved into place when
    the block ends without an exception (then `rows` and `sha256` are set).
    """

    def __init__(self, path: Path, table: TableSchema, where: str | None = None) -> None:
        self.path, self.table, self.where = Path(path), table, where or str(path)
        self.rows = 0
        self.sha256 = ""
        self._rows: list[Mapping[str, Any]] = []
        self._batches: list[pa.Table] = []
        self._stack = ExitStack()
        self._writer: pq.ParquetWriter | None = None

    def __enter__(self) -> TableFileWriter:
        handle = self._stack.enter_context(atomic_file(self.path))
        self._writer = pq.ParquetWriter(handle, self.table.arrow(), **_writer_options())
        return self

    def write(self, data: Rows) -> None:
        """Add rows: a list of `{column: value}` rows, a `{column: values}` mapping or a Table."""
        if isinstance(data, list):
            self._rows.extend(data)
            if len(self._rows) >= ROW_GROUP_SIZE:
                self._conform_rows()
        elif data is not None:
            self._batches.append(conform_table(data, self.table, self.where))
        self._flush(final=False)

    def write_row(self, row: Mapping[str, Any]) -> None:
        """Add one `{column: value}` row."""
        self._rows.append(row)
        if len(self._rows) >= ROW_GROUP_SIZE:
            self._conform_rows()
            self._flush(final=False)

    def _conform_rows(self) -> None:
        if self._rows:
            self._batches.append(conform_table(self._rows, self.table, self.where))
            self._rows = []

    def _flush(self, final: bool) -> None:
        """Write every full row group held (and, when `final`, the rest)."""
        held = sum(b.num_rows for b in self._batches)
        if held < ROW_GROUP_SIZE and not final:
            return
        pending = pa.concat_tables(self._batches) if self._batches else self.table.arrow().empty_table()
        full = held if final else held - held % ROW_GROUP_SIZE
        if full or (final and self.rows == 0):  # an empty file still gets its (empty) row group
            self._writer.write_table(pending.slice(0, full), row_group_size=ROW_GROUP_SIZE)
        self.rows += full
        rest = pending.slice(full)
        self._batches = [rest] if rest.num_rows else []

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            try:
                self._conform_rows()
                self._flush(final=True)
            except BaseException as error:
                self._abort(type(error), error, error.__traceback__)
                raise
            self._writer.close()
            self._stack.close()  # moves the file into place
            self.sha256 = sha256_file(self.path)
        else:
            self._abort(exc_type, exc, tb)

    def _abort(self, exc_type: Any, exc: Any, tb: Any) -> None:
        """Close the writer and remove the temporary (the exception goes on)."""
        try:
            self._writer.close()
        finally:
            self._stack.__exit__(exc_type, exc, tb)


def write_table_file(path: Path, data: Rows, table: TableSchema, where: str | None = None) -> tuple[int, str]:
    """Conform `data` to `table`, write it atomically to `path`; returns (rows, sha256)."""
    conformed = conform_table(data, table, where or str(path))
    payload = parquet_bytes(conformed)
    atomic_write_bytes(path, payload)
    return conformed.num_rows, sha256_bytes(payload)


def file_version(path: Path) -> str:
    """The contract version recorded in a Parquet file's schema metadata ('' if none)."""
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowInvalid) as err:
        raise DatasetError(f"{path}: cannot open Parquet file ({err})") from err
    return (schema.metadata or {}).get(META_SCHEMA_VERSION, b"").decode()


def open_table_file(path: Path, table: TableSchema, columns: Sequence[str] | None = None,
                    expected: str | None = None) -> pq.ParquetFile:
    """Open one file of `table`, checking its contract version (at least `expected`, default the
    table's `since`) and the types of `columns` (default: all of the table's)."""
    expected = table.since if expected is None else expected
    found = file_version(path)
    if not version_accepted(found, expected):
        raise SchemaVersionError(f"{path}: written with schema version {found or 'none'!r}, this reader expects "
                                 f"{expected!r}; rebuild the dataset with this version of the toolkit")
    parquet = pq.ParquetFile(path)
    stored = parquet.schema_arrow
    for name in columns if columns is not None else table.names:
        want = table.column(name).arrow_type
        if name not in stored.names:
            raise DatasetError(f"{path}: no column {name!r} (table {table.dataset}.{table.name})")
        if not stored.field(name).type.equals(want):
            raise DatasetError(f"{path}: column {name!r} is {stored.field(name).type}, the contract says {want}")
    return parquet


def read_table_file(path: Path, table: TableSchema, columns: Sequence[str] | None = None,
                    filters: Any = None) -> pa.Table:
    """One checked file as a Table (optionally some columns, pyarrow `filters`)."""
    open_table_file(path, table, columns)
    return pq.read_table(path, columns=list(columns) if columns is not None else None, filters=filters)


def iter_table_batches(paths: Sequence[Path], table: TableSchema,
                       columns: Sequence[str]) -> Iterator[tuple[Path, pa.RecordBatch]]:
    """`columns` of checked files, one row group at a time, with the file each came from."""
    for path in paths:
        for batch in open_table_file(path, table, columns).iter_batches(columns=list(columns)):
            yield path, batch
