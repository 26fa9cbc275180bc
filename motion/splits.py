"""Split files shared by the builds: lists of ids, one per line, that fix an item's split.

HumanML3D ships `train.txt` / `val.txt` / `test.txt`; a SAMP build takes a file of test takes.
An id listed in two split files is an error (it would leak between training and evaluation).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from motion.errors import MotionInputError

SPLIT_FILES = {"train": "train.txt", "val": "val.txt", "test": "test.txt"}
# The SAMP takes the official TeSMo release evaluates on (one per object kind).
TESMO_SAMP_TEST_TAKES = ("chair_mo019", "armchair019", "highstool019", "reebokstep020")


def read_ids(path: Path) -> list[str]:
    """Ids listed in a file, one per line (blank lines ignored); MotionInputError naming the
    file when it cannot be read."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as error:
        raise MotionInputError(path, f"cannot read split file: {error.strerror}",
                               kind="missing_split") from None
    return [line.strip() for line in lines if line.strip()]


def present_split_files(root: Path) -> dict[str, Path]:
    """The HumanML3D-style split files (`train.txt`, `val.txt`, `test.txt`) under `root`."""
    paths = {split: Path(root) / name for split, name in SPLIT_FILES.items()}
    return {split: path for split, path in paths.items() if path.is_file()}


def listed_splits(files: Mapping[str, Path]) -> dict[str, str]:
    """id -> split from split files (split -> path).

    Raises:
        MotionInputError: an id listed in more than one file (names the id and the files).
    """
    where: dict[str, list[str]] = {}
    for split, path in files.items():
        for item in dict.fromkeys(read_ids(path)):
            where.setdefault(item, []).append(split)
    repeated = {item: splits for item, splits in where.items() if len(splits) > 1}
    if repeated:
        item, splits = min(repeated.items())
        names = " and ".join(str(files[s]) for s in splits)
        more = f" ({len(repeated) - 1} more ids are in several files)" if len(repeated) > 1 else ""
        folder = Path(files[splits[0]]).parent
        raise MotionInputError(folder, f"id {item} is listed in {names}; an id belongs to one "
                               f"split{more}", kind="split_conflict")
    return {item: splits[0] for item, splits in where.items()}
