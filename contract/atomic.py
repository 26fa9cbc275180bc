"""Atomic file writes and content hashes, used by every writer of the project.

A file is written to a hidden temporary name in its final directory, flushed, and moved into
place with `os.replace`, so a killed writer leaves the old file, the new file or a stale
temporary (`remove_stale_tmp`), never a truncated one.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

TMP_TAG = ".tmp-"


def temporary_path(path: Path) -> Path:
    """The hidden temporary name `path` is written under before it is moved into place: unique
    to the writing host and process, so writers on several nodes of a shared folder never share one."""
    path = Path(path)
    return path.with_name(f".{path.name}{TMP_TAG}{socket.gethostname()}-{os.getpid()}")


@contextmanager
def atomic_file(path: Path) -> Iterator[BinaryIO]:
    """A binary handle on a temporary file beside `path`, moved onto `path` (after a flush and
    an fsync) when the block ends without an exception; removed when it raises."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    try:
        with open(tmp, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write(path: Path, write: Callable[[BinaryIO], Any]) -> Path:
    """Call `write(handle)` on a temporary file beside `path`, then move it onto `path`."""
    with atomic_file(path) as handle:
        write(handle)
    return Path(path)


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write `data` to `path` atomically."""
    return atomic_write(path, lambda handle: handle.write(data))


def atomic_write_text(path: Path, text: str) -> Path:
    """Write UTF-8 `text` to `path` atomically."""
    return atomic_write_bytes(path, text.encode())


def atomic_write_json(path: Path, value: Any, indent: int | None = 1, sort_keys: bool = True) -> Path:
    """Write `value` as JSON (with a final newline) to `path` atomically."""
    return atomic_write_text(path, json.dumps(value, indent=indent, sort_keys=sort_keys) + "\n")


def remove_stale_tmp(directory: Path) -> int:
    """Delete temporaries left by killed writers anywhere under `directory`; returns how many."""
    removed = 0
    for path in Path(directory).rglob(f".*{TMP_TAG}*"):
        if path.is_file():
            path.unlink()
            removed += 1
    return removed


def sha256_bytes(data: bytes) -> str:
    """Hex sha256 of `data`."""
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
