"""HumanML3D folder reader/writer on the hand-made fixture and on tmp folders."""

from pathlib import Path

import numpy as np
import pytest

from motion.errors import MotionInputError
from motion.formats.humanml3d import (
    Caption,
    HumanML3DClip,
    format_caption_line,
    iter_humanml3d,
    parse_caption_line,
    read_humanml3d,
    read_split,
    tokenize,
    write_humanml3d,
)
from motion.skeleton import target_skeleton_positions

FIXTURE = Path(__file__).parent / "fixtures" / "humanml3d"
SMALL = dict(min_frames=10, max_frames=30, drop_frames=40)


def _walk(num_frames: int) -> np.ndarray:
    t = np.arange(num_frames)[:, None, None] / 20.0
    return (target_skeleton_positions()[None] + t * np.array([0.0, 0.0, 1.0])).astype(np.float32)


def test_error_message_names_path_and_reason():
    error = MotionInputError(Path("a/b.npy"), "broken", kind="corrupt_npy")
    assert str(error) == "a/b.npy: broken"
    assert (error.path, error.reason, error.kind) == ("a/b.npy", "broken", "corrupt_npy")
    assert isinstance(error, ValueError)


def test_fixture_clips_and_skips():
    result = read_humanml3d(FIXTURE, split="train", **SMALL)
    ids = [c.motion_id for c in result.clips]
    assert ids == ["000001", "000001_5_25", "M000001", "000008"]
    assert dict(result.skipped) == {
        "too_short": 2, "non_finite": 1, "bad_shape": 1, "corrupt_npy": 1, "missing_text": 1,
        "empty_text": 1, "bad_caption": 1, "too_long": 1, "missing_joints": 1,
    }
    details = dict(result.skip_details)
    assert "000003.npy" in details["000003"] and "NaN" in details["000003"]
    assert "texts/000006.txt" in details["000006"]
    assert "line 2" in details["000008"]
    assert set(details) >= {"000001_20_28", "000002", "000004", "000005", "000009", "000010"}
    assert result.mean.shape == (263,) and result.std.shape == (263,)


def test_whole_and_sub_clip_content():
    clips = {c.motion_id: c for c in read_humanml3d(FIXTURE, ids=["000001"], **SMALL).clips}
    full = np.load(FIXTURE / "new_joints" / "000001.npy")
    whole, sub = clips["000001"], clips["000001_5_25"]
    # The nan#nan caption counts as a whole-motion caption, as in MDM.
    assert [c.text for c in whole.captions] == ["a person walks forward.",
                                                "someone walks straight ahead slowly."]
    assert whole.captions[0].tokens == ["a/DET", "person/NOUN", "walk/VERB", "forward/ADV"]
    np.testing.assert_array_equal(whole.joints, full)
    np.testing.assert_array_equal(sub.joints, full[5:25])
    assert sub.captions[0].text == "a man takes a few steps forward."
    assert sub.captions[0].is_whole  # the sub-clip's caption covers the whole sub-clip
    assert whole.features is None and whole.source == FIXTURE / "new_joints" / "000001.npy"


def test_long_clip_crop_is_seeded_and_reproducible():
    full = np.load(FIXTURE / "new_joints" / "000008.npy")
    starts = set()
    for seed in range(6):
        (clip,) = read_humanml3d(FIXTURE, ids=["000008"], seed=seed, **SMALL).clips
        again = read_humanml3d(FIXTURE, ids=["000008"], seed=seed, **SMALL).clips[0]
        np.testing.assert_array_equal(clip.joints, again.joints)
        assert len(clip.joints) == 30
        start = int(np.argmin(np.abs(full[:, 0, 2] - clip.joints[0, 0, 2])))
        np.testing.assert_array_equal(clip.joints, full[start : start + 30])
        starts.add(start)
    assert len(starts) > 1


def test_default_lengths_skip_short_fixture():
    result = read_humanml3d(FIXTURE, split="val")
    assert result.clips == [] and result.skipped == {"too_short": 3}


@pytest.mark.parametrize("motion_id, kind", [
    ("000003", "non_finite"), ("000004", "bad_shape"), ("000005", "corrupt_npy"),
    ("000006", "missing_text"), ("000007", "empty_text"), ("000008", "bad_caption"),
    ("000010", "missing_joints"),
])
def test_strict_mode_raises(motion_id, kind):
    with pytest.raises(MotionInputError) as info:
        list(iter_humanml3d(FIXTURE, ids=[motion_id], strict=True, **SMALL))
    assert info.value.kind == kind and motion_id in info.value.path


def test_missing_split_file_raises(tmp_path):
    with pytest.raises(MotionInputError, match="split file"):
        read_split(tmp_path, "train")
    with pytest.raises(ValueError):
        read_split(tmp_path, "holdout")


def test_caption_line_parsing():
    caption = parse_caption_line("a man jumps.#a/DET man/NOUN jump/VERB#nan#nan", Path("x.txt"), 1)
    assert caption == Caption("a man jumps.", ["a/DET", "man/NOUN", "jump/VERB"], 0.0, 0.0)
    for bad in ("no hashes", "a#b#zero#1.0", "a#b#1.0#inf", "#tokens#0.0#0.0"):
        with pytest.raises(MotionInputError, match="x.txt: line 3"):
            parse_caption_line(bad, Path("x.txt"), 3)
    assert format_caption_line(Caption("a man jumps.", [], 0.5, 2.0)) == \
        "a man jumps.#a/DET man/NOUN jump/VERB#0.5#2.0"
    with pytest.raises(ValueError):
        format_caption_line(Caption("a # b", []))


def test_tokenizer_tags_and_lemmas():
    assert tokenize("A person is sitting down, then turns left.") == [
        "a/DET", "person/NOUN", "is/AUX", "sit/VERB", "down/ADV", "then/ADV", "turn/VERB",
        "left/ADV",
    ]
    assert tokenize("He kicked with his right leg twice") == [
        "he/PRON", "kick/VERB", "with/ADP", "his/DET", "right/ADJ", "leg/NOUN", "twice/NUM",
    ]
    assert tokenize("the walk goes counter-clockwise quickly") == [
        "the/DET", "walk/NOUN", "go/VERB", "counterclockwise/ADV", "quickly/ADV",
    ]


def test_write_read_round_trip_with_features_and_sub_clips(tmp_path):
    rng = np.random.default_rng(0)
    clips = [
        HumanML3DClip("000100", _walk(50), rng.normal(size=(50, 263)).astype(np.float32),
                      [Caption("a person walks.", []), Caption("a person turns.", [], 1.0, 2.0)],
                      Path("unused")),
        HumanML3DClip("M000100", _walk(45)[:, :, ::-1].copy(),
                      rng.normal(size=(45, 263)).astype(np.float32),
                      [Caption("walks back and forth", ["walk/VERB"], 0.0, 0.0)], Path("unused")),
    ]
    mean, std = np.zeros(263), np.ones(263)
    write_humanml3d(tmp_path, clips, {"train": ["000100", "M000100"], "test": []}, mean, std)
    assert read_split(tmp_path, "train") == ["000100", "M000100"]
    assert read_split(tmp_path, "test") == []
    result = read_humanml3d(tmp_path, split="train", min_frames=20)
    got = {c.motion_id: c for c in result.clips}
    assert sorted(got) == ["000100", "000100_20_40", "M000100"] and not result.skipped
    np.testing.assert_array_equal(got["000100"].joints, clips[0].joints)
    np.testing.assert_array_equal(got["000100"].features, clips[0].features)
    np.testing.assert_array_equal(got["000100_20_40"].joints, clips[0].joints[20:40])
    np.testing.assert_array_equal(got["000100_20_40"].features, clips[0].features[20:40])
    assert got["000100"].captions[0].tokens == ["a/DET", "person/NOUN", "walk/VERB"]
    assert got["M000100"].captions[0].tokens == ["walk/VERB"]
    np.testing.assert_array_equal(result.std, std)


def test_bad_features_are_skipped(tmp_path):
    clip = HumanML3DClip("000200", _walk(50), np.zeros((50, 263), np.float32),
                         [Caption("a person walks.", [])], Path("unused"))
    write_humanml3d(tmp_path, [clip], {"all": ["000200"]})
    np.save(tmp_path / "new_joint_vecs" / "000200.npy", np.zeros((49, 263), np.float32))
    result = read_humanml3d(tmp_path, split="all")
    assert result.clips == [] and result.skipped == {"bad_shape": 1}
    (tmp_path / "new_joint_vecs" / "000200.npy").unlink()
    assert read_humanml3d(tmp_path, split="all").skipped == {"missing_features": 1}


def test_writer_rejects_bad_clips(tmp_path):
    good = HumanML3DClip("000300", _walk(50), None, [Caption("a person walks.", [])], Path("x"))
    bad_shape = HumanML3DClip("000301", _walk(50)[:, :20], None, good.captions, Path("x"))
    with pytest.raises(ValueError, match="000301"):
        write_humanml3d(tmp_path, [good, bad_shape], {})
    with pytest.raises(ValueError, match="not written"):
        write_humanml3d(tmp_path, [good], {"train": ["000300", "999999"]})
    with pytest.raises(ValueError, match="safe file name"):
        unsafe = HumanML3DClip("../x", _walk(50), None, good.captions, Path("x"))
        write_humanml3d(tmp_path, [unsafe], {})


def test_writer_takes_clips_from_a_generator_one_at_a_time(tmp_path):
    captions = [Caption("a person walks.", [])]
    seen = []

    def clips():
        for k in range(3):
            seen.append(k)
            yield HumanML3DClip(f"00040{k}", _walk(50), None, captions, Path("x"))

    write_humanml3d(tmp_path, clips(), {"train": ["000400", "000402"]})
    assert seen == [0, 1, 2]
    assert sorted(p.name for p in (tmp_path / "new_joints").iterdir()) == ["000400.npy", "000401.npy", "000402.npy"]
    assert (tmp_path / "train.txt").read_text() == "000400\n000402\n"
    write_humanml3d(tmp_path / "empty", [], {})
    assert (tmp_path / "empty" / "new_joints").is_dir() and (tmp_path / "empty" / "texts").is_dir()
