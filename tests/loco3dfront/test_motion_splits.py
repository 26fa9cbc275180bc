"""Motion splits: HumanML3D's split files decide, a seeded draw only without them."""

from pathlib import Path

import pytest

from contract.dataset import open_dataset
from loco3dfront.build import LocoBuildConfig
from loco3dfront.motion_splits import assign_split, motion_splits
from loco3dfront.pairs import PairConfig
from motion.errors import MotionInputError
from motion.seeding import SplitConfig
from pipelines.build.executor import ExecutorConfig
from pipelines.build.loco3dfront import timed_build
from tests.helpers import sources

SEED = 3


def _folder(tmp_path: Path, ids: list[str], splits: dict[str, list[str]]) -> Path:
    """A HumanML3D folder with empty joint files (only their names are read) and split files."""
    (tmp_path / "new_joints").mkdir()
    for motion_id in ids:
        (tmp_path / "new_joints" / f"{motion_id}.npy").write_bytes(b"")
    for split, listed in splits.items():
        (tmp_path / f"{split}.txt").write_text("".join(f"{i}\n" for i in listed))
    return tmp_path


def _disagreeing(ids: list[str]) -> dict[str, list[str]]:
    """Split files that put every id in another split than the seeded draw does."""
    other = {"train": "test", "val": "train", "test": "train"}
    splits: dict[str, list[str]] = {"train": [], "val": [], "test": []}
    for motion_id in ids:
        splits[other[assign_split(SEED, f"motion:{motion_id}", SplitConfig())]].append(motion_id)
    return splits


def test_split_files_decide_and_a_mirrored_copy_follows_its_original(tmp_path):
    folder = _folder(tmp_path, ["000001", "M000001", "000002", "000003", "M000009"],
                     {"train": ["000001", "M000001", "000003"], "test": ["000002", "M000009"], "val": []})
    splits = motion_splits(folder, SEED, SplitConfig())
    assert splits.items == {"train": ["000001", "000003"], "val": [], "test": ["000002", "M000009"]}
    assert splits.mirrored_copies == 1 and splits.unlisted == ()
    assert splits.record == {"rule": "split_files", "files": ["test.txt", "train.txt", "val.txt"],
                             "unlisted": 0, "unlisted_motions": "leave_out", "listed_not_found": 0}


def test_a_mirror_listing_stands_for_an_unlisted_original_and_must_agree(tmp_path):
    folder = _folder(tmp_path, ["000001", "M000001"], {"test": ["M000001"]})
    assert motion_splits(folder, SEED, SplitConfig()).items["test"] == ["000001"]
    (folder / "train.txt").write_text("000001\n")
    with pytest.raises(MotionInputError, match="000001 is listed in train.txt but its mirror M000001 in test.txt"):
        motion_splits(folder, SEED, SplitConfig())


def test_an_id_in_two_split_files_is_an_error_naming_the_id_and_the_files(tmp_path):
    folder = _folder(tmp_path, ["000001", "000002"], {"train": ["000001", "000002"], "val": ["000002"]})
    with pytest.raises(MotionInputError) as error:
        motion_splits(folder, SEED, SplitConfig())
    assert f"id 000002 is listed in {folder / 'train.txt'} and {folder / 'val.txt'}" in str(error.value)


def test_an_unlisted_motion_is_counted_and_left_out_or_put_in_train(tmp_path):
    folder = _folder(tmp_path, ["000001", "000002", "000003"], {"test": ["000001"], "train": ["000004"]})
    left_out = motion_splits(folder, SEED, SplitConfig())
    assert left_out.items == {"train": [], "val": [], "test": ["000001"]}
    assert left_out.unlisted == ("000002", "000003")
    assert left_out.record["unlisted"] == 2 and left_out.record["listed_not_found"] == 1
    in_train = motion_splits(folder, SEED, SplitConfig(), unlisted="train")
    assert in_train.items == {"train": ["000002", "000003"], "val": [], "test": ["000001"]}
    assert in_train.record["unlisted_motions"] == "train"


def test_a_folder_without_split_files_gets_the_seeded_draw(tmp_path):
    ids = [f"{i:06d}" for i in range(40)]
    folder = _folder(tmp_path, ids, {"all": ids})
    splits = motion_splits(folder, SEED, SplitConfig())
    assert splits.record["rule"] == "seeded_draw"
    for split, listed in splits.items.items():
        assert listed and all(assign_split(SEED, f"motion:{i}", SplitConfig()) == split for i in listed)
    assert sorted(sum(splits.items.values(), [])) == ids


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, dict[str, list[str]], dict]:
    """A build from a HumanML3D folder whose split files disagree with the seeded draw, and
    one motion listed nowhere."""
    root = tmp_path_factory.mktemp("split-sources")
    front, future = sources.write_houses(root, houses=3, seed=1)
    ids = [f"{i:06d}" for i in range(6)]
    listed = _disagreeing(ids[:-1])
    humanml3d = sources.write_locomotion(root, clips=len(ids), seed=2, splits=listed)
    out = root / "loco3dfront"
    config = LocoBuildConfig(humanml3d=str(humanml3d), front=str(front), future=str(future), out=str(out),
                             seed=SEED, motions_per_shard=3, pairs=PairConfig(rooms_per_clip=2))
    summary = timed_build(config, ExecutorConfig(progress=False))
    return out, listed, summary


def test_test_motions_of_the_split_files_are_only_in_test_pairs(built):
    out, listed, summary = built
    assert listed["test"] and listed["train"]
    pairs = open_dataset(out).table("pairs", columns=["source_motion_id", "split"]).to_pylist()
    split_of = {i: split for split, ids in listed.items() for i in ids}
    assert {p["split"] for p in pairs} >= {"train", "test"}
    for pair in pairs:
        assert pair["split"] == split_of[pair["source_motion_id"]]
    assert "000005" not in {p["source_motion_id"] for p in pairs}
    manifest = open_dataset(out).manifest
    assert manifest.extra["splits"]["rule"] == "split_files"
    assert manifest.extra["unlisted_motion_ids"] == ["000005"]
    assert summary["splits"] == manifest.extra["splits"] and summary["splits"]["unlisted"] == 1
