"""Take splits: a user's test-takes file, else TeSMo's test takes, else a seeded draw."""

import pytest

from motion.errors import MotionInputError
from motion.seeding import SplitConfig, ranked_split
from motion.splits import TESMO_SAMP_TEST_TAKES
from motion.synth.dataset import take_id
from sampaug.take_splits import take_splits

NAMES = [f"{take_id(i)}.bvh" for i in range(30)] + ["sub/reebokstep020_stageII.pkl"]


def test_the_tesmo_test_takes_the_source_holds_are_the_test_split():
    items, record = take_splits(NAMES, 0, SplitConfig())
    assert items["test"] == ["armchair019.bvh", "chair_mo019.bvh", "sub/reebokstep020_stageII.pkl"]
    assert record == {"rule": "tesmo_test_takes", "test_takes": ["armchair019", "chair_mo019", "reebokstep020"],
                      "missing": ["highstool019"]}
    assert items["val"] and sorted(sum(items.values(), [])) == sorted(NAMES)


def test_the_procedural_source_names_every_tesmo_test_take_at_paper_scale():
    names = [take_id(i) for i in range(80)]
    assert len(set(names)) == 80 and set(TESMO_SAMP_TEST_TAKES) <= set(names)
    assert [take_id(i) for i in range(3)] == ["armchair001", "chair_mo001", "chair_mo019"]


def test_without_those_takes_the_split_is_the_seeded_draw():
    names = ["a.bvh", "b.bvh", "c.bvh", "d.bvh"]
    items, record = take_splits(names, 4, SplitConfig())
    assert record["rule"] == "seeded_draw" and items == ranked_split(names, 4, "take", 0.05, 0.10)


def test_a_test_takes_file_replaces_the_default_and_must_name_known_takes(tmp_path):
    path = tmp_path / "test.txt"
    path.write_text("armchair001\n\nhighstool001\n")
    items, record = take_splits(NAMES, 0, SplitConfig(), path)
    assert items["test"] == ["armchair001.bvh", "highstool001.bvh"]
    assert "chair_mo019.bvh" in items["train"] + items["val"]
    assert record == {"rule": "test_takes_file", "file": str(path), "test_takes": ["armchair001", "highstool001"]}
    path.write_text("armchair001\nsit000\n")
    with pytest.raises(MotionInputError, match="test.txt: lists takes the SAMP folder does not hold: sit000"):
        take_splits(NAMES, 0, SplitConfig(), path)
