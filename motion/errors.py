"""The project-wide exception for bad input files."""

from __future__ import annotations

from os import PathLike


class MotionInputError(ValueError):
    """A bad input file: message ``"<path>: <reason>"``.

    Args:
        path: the offending file (or folder).
        reason: what is wrong with it, in words.
        kind: a short machine-readable reason code (e.g. ``"corrupt_npy"``) used to count skips.
    """

    def __init__(self, path: str | PathLike[str], reason: str, *, kind: str = "invalid") -> None:
        self.path = str(path)
        self.reason = reason
        self.kind = kind
        super().__init__(f"{self.path}: {reason}")
