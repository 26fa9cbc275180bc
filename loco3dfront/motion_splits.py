"""Motion splits of the Loco-3D-FRONT build.

A HumanML3D folder with split files (`train.txt`, `val.txt`, `test.txt`) decides each motion's
split, so that HumanML3D's test motions never reach Loco-3D-FRONT's training pairs; a motion
listed in none is left out and counted (or put in train, `unlisted="train"`). A folder without
split files gets a seeded draw per motion. Mirrored copies (`M<id>` beside `<id>`) are left out
because the build mirrors every clip itself; the mirrored rows keep their source motion's split,
and a copy's listing stands for its original when the original is not listed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from motion.errors import MotionInputError
from motion.formats.humanml3d import JOINTS_DIR
from motion.mirror import MIRROR_PREFIX
from motion.seeding import SPLITS, SplitConfig, item_rng
from motion.splits import listed_splits, present_split_files

Unlisted = Literal["leave_out", "train"]


@dataclass(frozen=True)
class MotionSplits:
    """Motion file ids by split, and how they were decided.

    Attributes:
        items: split -> sorted motion ids (mirrored copies left out).
        mirrored_copies: `M` copies left out because their original is present.
        record: the rule and its counts (the manifest's `extra["splits"]`).
        unlisted: ids in no split file (left out, or put in train, as `record` says).
    """

    items: dict[str, list[str]]
    mirrored_copies: int
    record: dict
    unlisted: tuple[str, ...] = field(default=())


def assign_split(seed: int, key: str, splits: SplitConfig) -> str:
    """Deterministic split of an item from its own generator."""
    u = item_rng(seed, f"split:{key}").random()
    return "test" if u < splits.test else "val" if u < splits.test + splits.val else "train"


def _listed_split(motion_id: str, listed: dict[str, str], mirror_present: bool, folder: Path) -> str | None:
    own = listed.get(motion_id)
    mirror_id = MIRROR_PREFIX + motion_id
    mirror = listed.get(mirror_id) if mirror_present else None
    if own is not None and mirror is not None and own != mirror:
        raise MotionInputError(folder, f"{motion_id} is listed in {own}.txt but its mirror {mirror_id} "
                               f"in {mirror}.txt; a motion and its mirror belong to one split",
                               kind="split_conflict")
    return own if own is not None else mirror


def motion_splits(humanml3d: Path, seed: int, splits: SplitConfig, max_motions: int | None = None,
                  unlisted: Unlisted = "leave_out") -> MotionSplits:
    """The motions of a HumanML3D folder by split (see the module docstring).

    Raises:
        MotionInputError: an id in several split files, or a motion and its mirror in two.
    """
    folder = Path(humanml3d)
    ids = sorted(p.stem for p in (folder / JOINTS_DIR).glob("*.npy"))
    present = set(ids)
    kept = [i for i in ids if not (i.startswith(MIRROR_PREFIX) and i[len(MIRROR_PREFIX):] in present)]
    mirrored_copies = len(ids) - len(kept)
    if max_motions is not None:
        kept = kept[:max_motions]
    items: dict[str, list[str]] = {s: [] for s in SPLITS}
    files = present_split_files(folder)
    if not files:
        for motion_id in kept:
            items[assign_split(seed, f"motion:{motion_id}", splits)].append(motion_id)
        record = {"rule": "seeded_draw", "seed": seed, "val": splits.val, "test": splits.test}
        return MotionSplits(items, mirrored_copies, record)
    listed = listed_splits(files)
    left_out = []
    for motion_id in kept:
        split = _listed_split(motion_id, listed, MIRROR_PREFIX + motion_id in present, folder)
        if split is None:
            left_out.append(motion_id)
            if unlisted == "leave_out":
                continue
            split = "train"
        items[split].append(motion_id)
    record = {"rule": "split_files", "files": sorted(p.name for p in files.values()),
              "unlisted": len(left_out), "unlisted_motions": unlisted,
              "listed_not_found": len(set(listed) - present)}
    return MotionSplits(items, mirrored_copies, record, tuple(left_out))
