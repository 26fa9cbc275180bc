import json

import pytest

from contract.atomic import (
    atomic_write,
    atomic_write_json,
    remove_stale_tmp,
    sha256_bytes,
    sha256_file,
)


def test_atomic_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "sub" / "a.json"
    atomic_write_json(path, {"b": 1, "a": [1, 2]})
    assert path.read_text() == '{\n "a": [\n  1,\n  2\n ],\n "b": 1\n}\n'
    atomic_write_json(path, {"c": 3}, indent=None)
    assert json.loads(path.read_text()) == {"c": 3}
    assert [p.name for p in path.parent.iterdir()] == ["a.json"]
    assert sha256_file(path) == sha256_bytes(path.read_bytes())


def test_a_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "a.bin"
    path.write_bytes(b"old")

    def fail(handle):
        handle.write(b"half")
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError):
        atomic_write(path, fail)
    assert path.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["a.bin"]


def test_remove_stale_tmp_removes_only_temporaries(tmp_path):
    (tmp_path / "pairs").mkdir()
    (tmp_path / "pairs" / ".train-00000-of-00001.parquet.tmp-123").write_bytes(b"x")
    (tmp_path / "pairs" / "train-00000-of-00001.parquet").write_bytes(b"y")
    assert remove_stale_tmp(tmp_path) == 1
    assert [p.name for p in (tmp_path / "pairs").iterdir()] == ["train-00000-of-00001.parquet"]
