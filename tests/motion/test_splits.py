import pytest

from motion.errors import MotionInputError
from motion.splits import listed_splits, present_split_files, read_ids


def test_split_files_map_ids_to_their_split(tmp_path):
    (tmp_path / "train.txt").write_text("a\n\nb\n")
    (tmp_path / "test.txt").write_text("c\n")
    (tmp_path / "all.txt").write_text("a\nb\nc\n")
    files = present_split_files(tmp_path)
    assert files == {"train": tmp_path / "train.txt", "test": tmp_path / "test.txt"}
    assert listed_splits(files) == {"a": "train", "b": "train", "c": "test"}


def test_an_id_in_two_files_names_the_id_the_files_and_how_many_more(tmp_path):
    for name, ids in (("train.txt", "a\nb\nc\n"), ("val.txt", "b\n"), ("test.txt", "c\na\n")):
        (tmp_path / name).write_text(ids)
    with pytest.raises(MotionInputError, match=r"id a is listed in .*train.txt and .*test.txt.*\(2 more ids"):
        listed_splits(present_split_files(tmp_path))


def test_an_unreadable_split_file_is_named(tmp_path):
    with pytest.raises(MotionInputError, match="nope.txt: cannot read split file"):
        read_ids(tmp_path / "nope.txt")
