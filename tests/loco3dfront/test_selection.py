from loco3dfront.selection import SelectionConfig, locomotion_reason

CONFIG = SelectionConfig()


def test_locomotion_words_keep_a_clip():
    assert locomotion_reason(["a person walks forward slowly"], 80, CONFIG) is None
    assert locomotion_reason(["someone jogs in a circle", "a man runs"], 80, CONFIG) is None
    assert locomotion_reason(["a person side steps to the left"], 80, CONFIG) is None


def test_excluded_words_and_missing_words_drop_it():
    assert locomotion_reason(["a person walks to a chair and sits down"], 80, CONFIG) == "excluded_word"
    assert locomotion_reason(["a person jumps forward"], 80, CONFIG) == "excluded_word"
    assert locomotion_reason(["a person waves both hands"], 80, CONFIG) == "no_locomotion_word"
    assert locomotion_reason([], 80, CONFIG) == "no_caption"


def test_length_and_configurable_lists():
    assert locomotion_reason(["a person walks"], 39, CONFIG) == "too_short"
    custom = SelectionConfig(include=("wave",), exclude=())
    assert locomotion_reason(["a person waves both hands"], 80, custom) is None
