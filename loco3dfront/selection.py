"""Selection of locomotion clips from a HumanML3D folder by caption words and length."""

from __future__ import annotations

import re
from dataclasses import dataclass

DEFAULT_INCLUDE: tuple[str, ...] = (
    "walk", "run", "ran", "jog", "stroll", "stride", "strode", "pace", "march", "wander",
    "sprint", "trot", "hike", "saunter", "amble", "tiptoe", "sidestep", "side-step", "step",
    "shuffle",
)
DEFAULT_EXCLUDE: tuple[str, ...] = (
    "sit", "sat", "seat", "lie", "lay", "lying", "jump", "hop", "crawl", "climb", "kneel",
    "squat", "dance", "swim", "fall", "fell", "roll", "cartwheel", "kick", "throw", "stairs",
    "ladder", "push-up", "pushup", "lift", "carry", "pick", "bend",
)


@dataclass(frozen=True)
class SelectionConfig:
    """Which clips count as locomotion.

    A word matches a caption token that starts with it ("walk" matches "walks", "walking");
    a clip is kept when some caption has an include word and no caption has an exclude word.
    """

    include: tuple[str, ...] = DEFAULT_INCLUDE
    exclude: tuple[str, ...] = DEFAULT_EXCLUDE
    min_frames: int = 40
    max_frames: int = 196


_TOKEN = re.compile(r"[a-z]+(?:-[a-z]+)*")


def _has_word(captions: list[str], words: tuple[str, ...]) -> bool:
    for caption in captions:
        for token in _TOKEN.findall(caption.lower()):
            if any(token.startswith(w) for w in words):
                return True
    return False


def locomotion_reason(captions: list[str], num_frames: int, config: SelectionConfig) -> str | None:
    """None when the clip is locomotion to keep, else the reason it is dropped."""
    if num_frames < config.min_frames:
        return "too_short"
    if not captions:
        return "no_caption"
    if _has_word(captions, config.exclude):
        return "excluded_word"
    if not _has_word(captions, config.include):
        return "no_locomotion_word"
    return None
