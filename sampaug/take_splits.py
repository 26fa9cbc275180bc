"""Take splits of the SAMP augmentation build.

The test takes are, in order of precedence: those of a user's file (`test_takes`: one take id
per line); the takes the official TeSMo release evaluates on
(`motion.splits.TESMO_SAMP_TEST_TAKES`), those of them the source holds; else a seeded rank of
all takes. The other takes are ranked (seeded) into val and train.
"""

from __future__ import annotations

from pathlib import Path

from motion.errors import MotionInputError
from motion.seeding import SplitConfig, ranked_split
from motion.splits import TESMO_SAMP_TEST_TAKES, read_ids
from sampaug.takes import take_id_of


def take_splits(names: list[str], seed: int, splits: SplitConfig,
                test_takes: Path | None = None) -> tuple[dict[str, list[str]], dict]:
    """Take files (paths relative to the SAMP folder) by split, and the rule used (the
    manifest's `extra["splits"]`).

    Raises:
        MotionInputError: `test_takes` cannot be read or names a take the folder does not hold.
    """
    ids = {take_id_of(Path(name)): name for name in names}
    if test_takes is not None:
        listed = list(dict.fromkeys(read_ids(test_takes)))
        unknown = [t for t in listed if t not in ids]
        if unknown:
            raise MotionInputError(test_takes, f"lists takes the SAMP folder does not hold: "
                                   f"{', '.join(unknown[:5])}" + (" ..." if len(unknown) > 5 else ""),
                                   kind="unknown_take")
        record = {"rule": "test_takes_file", "file": str(test_takes), "test_takes": sorted(listed)}
    else:
        listed = [t for t in TESMO_SAMP_TEST_TAKES if t in ids]
        if not listed:
            record = {"rule": "seeded_draw", "seed": seed, "val": splits.val, "test": splits.test}
            return ranked_split(names, seed, "take", splits.val, splits.test), record
        record = {"rule": "tesmo_test_takes", "test_takes": sorted(listed),
                  "missing": sorted(set(TESMO_SAMP_TEST_TAKES) - set(listed))}
    test = sorted(ids[t] for t in listed)
    rest = ranked_split([n for n in names if n not in test], seed, "take", splits.val, 0.0)
    return {**rest, "test": test}, record
