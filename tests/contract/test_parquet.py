import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from contract.errors import DatasetError, SchemaVersionError
from contract.parquet import (
    conform_table,
    parquet_bytes,
    read_table_file,
    write_table_file,
)
from contract.schema import SCHEMA_VERSION, Column, TableSchema

TABLE = TableSchema("d", "pairs", "items", (
    Column("item_id", pa.string(), "id"),
    Column("num_frames", pa.int32(), "frames T"),
    Column("values", pa.float32(), "values", ("num_frames", 2)),
    Column("pose", pa.float64(), "a 2 x 2 matrix", (2, 2)),
))


def _rows(n: int) -> dict:
    rng = np.random.default_rng(0)
    return {"item_id": [f"i{k}" for k in range(n)], "num_frames": [2] * n,
            "values": [rng.normal(size=(2, 2)) for _ in range(n)], "pose": [np.eye(2) * k for k in range(n)]}


def test_parquet_is_deterministic_documented_and_row_grouped(tmp_path):
    table = conform_table(_rows(600), TABLE, "test")
    assert parquet_bytes(table) == parquet_bytes(conform_table(_rows(600), TABLE, "test"))
    path = tmp_path / "pairs" / "train-00000-of-00001.parquet"
    rows, digest = write_table_file(path, table, TABLE)
    meta = pq.ParquetFile(path).metadata
    assert rows == 600 and meta.num_row_groups == 3
    assert meta.row_group(0).column(1).compression == "ZSTD"
    schema = pq.read_schema(path)
    assert schema.metadata[b"tesmo.schema_version"] == SCHEMA_VERSION.encode() and schema.metadata[b"tesmo.table"] == b"pairs"
    assert json.loads(schema.field("values").metadata[b"shape"]) == ["num_frames", 2]
    assert schema.field("values").metadata[b"doc"] == b"values"
    assert schema.field("pose").type == pa.list_(pa.float64(), 4)
    assert not list(tmp_path.rglob(".*"))  # no temporary left behind


def test_conform_rejects_wrong_columns_and_types():
    with pytest.raises(DatasetError, match=r"shard x.*missing \['num_frames', 'values', 'pose'\]"):
        conform_table({"item_id": ["a"]}, TABLE, "shard x")
    with pytest.raises(DatasetError, match=r"unexpected \['extra'\]"):
        conform_table({**_rows(1), "extra": [1]}, TABLE, "shard x")
    with pytest.raises(DatasetError, match="does not fit"):
        conform_table({**_rows(1), "values": [["not floats"]]}, TABLE, "shard x")
    with pytest.raises(DatasetError, match="does not fit"):
        conform_table({**_rows(1), "pose": [np.eye(3)]}, TABLE, "shard x")  # 9 values for a 2 x 2
    assert conform_table(None, TABLE, "x").num_rows == 0


def test_conform_flattens_nd_arrays_row_major():
    values = np.arange(4, dtype=np.float64).reshape(2, 2)
    table = conform_table({**_rows(1), "values": [values]}, TABLE, "x")
    assert table.column("values").to_pylist() == [[0.0, 1.0, 2.0, 3.0]]
    assert table.schema.field("values").type == pa.list_(pa.float32())


def test_conform_accepts_row_dicts_and_checks_their_columns():
    columns = _rows(3)
    rows = [dict(zip(columns, values)) for values in zip(*columns.values())]
    assert conform_table(rows, TABLE, "x").equals(conform_table(columns, TABLE, "x"))
    assert conform_table([], TABLE, "x").num_rows == 0
    with pytest.raises(DatasetError, match=r"shard y.*missing .*unexpected \['other'\]"):
        conform_table([rows[0], {"item_id": "b", "other": 1}], TABLE, "shard y")


def test_reader_refuses_other_versions_and_types_naming_the_file(tmp_path):
    path = tmp_path / "a.parquet"
    write_table_file(path, _rows(2), TABLE)
    assert read_table_file(path, TABLE, ["item_id"]).column("item_id").to_pylist() == ["i0", "i1"]
    old = conform_table(_rows(2), TABLE, "x").replace_schema_metadata({b"tesmo.schema_version": b"1.0"})
    pq.write_table(old, tmp_path / "old.parquet")
    with pytest.raises(SchemaVersionError, match=r"old.parquet: written with schema version '1.0', this reader "
                                                 r"expects '2.0'"):
        read_table_file(tmp_path / "old.parquet", TABLE)
    other = TableSchema("d", "pairs", "items", (Column("item_id", pa.int32(), "id"),))
    with pytest.raises(DatasetError, match=r"a.parquet: column 'item_id' is string, the contract says int32"):
        read_table_file(path, other)
    with pytest.raises(DatasetError, match="cannot open"):
        read_table_file(tmp_path / "missing.parquet", TABLE)


def test_a_table_reads_files_from_the_version_it_last_changed_in(tmp_path):
    """A minor version that adds columns to one table leaves the files of the others readable."""
    path = tmp_path / "t.parquet"
    old = conform_table(_rows(2), TABLE, "x").replace_schema_metadata({b"tesmo.schema_version": b"2.0"})
    pq.write_table(old, path)
    assert read_table_file(path, TABLE).num_rows == 2  # TABLE has not changed since 2.0
    newer = TableSchema("d", "pairs", "items", TABLE.columns, since="2.1")
    with pytest.raises(SchemaVersionError, match=r"written with schema version '2.0', this reader expects '2.1'"):
        read_table_file(path, newer)


@pytest.mark.parametrize("n", [0, 1, 255, 256, 257, 600])
def test_rows_written_as_they_come_are_the_bytes_of_one_write(tmp_path, n):
    from contract.parquet import TableFileWriter

    rows = _rows(n)
    expected = write_table_file(tmp_path / "whole.parquet", rows, TABLE)
    as_rows = [{name: rows[name][k] for name in rows} for k in range(n)]
    with TableFileWriter(tmp_path / "rows.parquet", TABLE) as writer:
        for k, row in enumerate(as_rows):
            writer.write_row(row) if k % 2 else writer.write([row])
    with TableFileWriter(tmp_path / "batches.parquet", TABLE) as batches:
        for start in range(0, n, 100):
            batches.write(conform_table(as_rows[start:start + 100], TABLE, "t"))
    assert (writer.rows, writer.sha256) == (batches.rows, batches.sha256) == expected
    assert (tmp_path / "rows.parquet").read_bytes() == (tmp_path / "whole.parquet").read_bytes()


def test_a_writer_that_fails_leaves_no_file(tmp_path):
    from contract.parquet import TableFileWriter

    with pytest.raises(DatasetError, match="columns differ"):
        with TableFileWriter(tmp_path / "bad.parquet", TABLE) as writer:
            writer.write_row({"item_id": "x"})
    with pytest.raises(RuntimeError, match="stop"):
        with TableFileWriter(tmp_path / "cut.parquet", TABLE) as writer:
            writer.write(_rows(3))
            raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []
