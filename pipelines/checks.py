"""Checks of a command's arguments before any work: one clear line for each user error.

Each check raises `UsageError` naming the option, the path and what is wrong; the command line
prints it as one line and exits 2. Tracebacks are for bugs only.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from contract.dataset import dataset_dir
from contract.errors import DatasetError


class UsageError(Exception):
    """A user error in a command's arguments or inputs (exit status 2, one line)."""


def _existing(option: str, path: Path | str, kind: str, is_kind, what: str) -> Path:
    path = Path(path)
    label = f" ({what})" if what else ""
    if not path.exists():
        raise UsageError(f"{option} {path}: no such {kind}{label}")
    if not is_kind(path):
        raise UsageError(f"{option} {path}: not a {kind}{label}")
    return path


def input_dir(option: str, path: Path | str, *, contains: Iterable[str] = (), glob: str | None = None,
              what: str = "") -> Path:
    """`path` must be a folder holding each of `contains` and, with `glob`, at least one match."""
    path = _existing(option, path, "folder", Path.is_dir, what)
    missing = [name for name in contains if not (path / name).exists()]
    if missing:
        raise UsageError(f"{option} {path}: not a {what or 'valid'} folder, it lacks {', '.join(missing)}")
    if glob is not None and next(path.glob(glob), None) is None:
        raise UsageError(f"{option} {path}: no {glob} files in it" + (f" ({what})" if what else ""))
    return path


def input_file(option: str, path: Path | str, what: str = "") -> Path:
    """`path` must be an existing file."""
    return _existing(option, path, "file", Path.is_file, what)


def input_checkpoint(option: str, path: Path | str, stages: tuple[str, ...] | None = None, kind: str = "model"):
    """`path` must be a checkpoint that loads safely (`model.core.checkpoint`): of `kind` ("model", then
    of one of `stages`, or "evaluator"); returns its config."""
    from model.core.checkpoint import KIND_NAMES, checkpoint_config  # noqa: PLC0415
    from model.evaluator.net import evaluator_config  # noqa: PLC0415

    input_file(option, path, f"{KIND_NAMES[kind]} checkpoint")
    try:
        return checkpoint_config(path, stages) if kind == "model" else evaluator_config(path)
    except ValueError as error:
        raise UsageError(f"{option} {error}") from None


def input_model(option: str, path: Path | str, stages: tuple[str, ...]):
    """The trained model of checkpoint `path` (`model.stages.trained`, read once), which must load safely
    and be of one of `stages`."""
    from model.stages.trained import model_from_checkpoint  # noqa: PLC0415

    input_file(option, path, "model checkpoint")
    try:
        return model_from_checkpoint(Path(path), stages)
    except ValueError as error:
        raise UsageError(f"{option} {error}") from None


def output_dir(option: str, path: Path | str) -> Path:
    """`path` must be a folder that can be created or written to."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path}: exists and is not a folder")
    parent = next((p for p in (path, *path.parents) if p.exists()), Path("."))
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {path}: cannot write there ({parent} is not a writable folder)")
    return path


def output_file(option: str, path: Path | str, suffixes: Iterable[str] = ()) -> Path:
    """`path` must be a file that can be written (its folder created or writable)."""
    path = Path(path)
    suffixes = tuple(suffixes)
    if suffixes and path.suffix not in suffixes:
        raise UsageError(f"{option} {path}: expected a {' or '.join(suffixes)} file")
    if path.is_dir():
        raise UsageError(f"{option} {path}: is a folder, expected a file")
    output_dir(option, path.parent)
    return path


def positive(option: str, value: int | float | None, allow_zero: bool = False) -> None:
    """A count or size given on the command line must be > 0 (or >= 0)."""
    if value is None:
        return
    if value < 0 or (value == 0 and not allow_zero):
        raise UsageError(f"{option} {value}: must be {'>= 0' if allow_zero else '> 0'}")


def input_dataset(option: str, data: Path | str, name: str) -> Path:
    """`DATA/<name>`, a finished build under the data root given as `option`."""
    try:
        return dataset_dir(Path(data), name)
    except DatasetError as error:
        raise UsageError(f"{option} {data}: {error}") from None
