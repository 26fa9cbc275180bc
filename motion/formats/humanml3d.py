"""The HumanML3D folder layout: reading (with sub-clips and validation) and writing.

Layout under ``root``::

    new_joints/<id>.npy       (N, 22, 3) float32 joint positions, y up, 20 fps
    new_joint_vecs/<id>.npy   (N, 263) float32 features (optional folder)

As in HumanML3D, both hold N frames: features are extracted from the N+1 processed frames of a
motion, and `new_joints` are the joints recovered from those features (`recover_from_ric`).
    texts/<id>.txt            lines ``caption#word/POS word/POS ...#start#end`` (seconds)
    train.txt val.txt test.txt train_val.txt all.txt   one id per line
    Mean.npy Std.npy          (263,) feature statistics (optional)

Mirrored motions are ordinary ids with an ``M`` prefix (``M000021``) next to the originals.

Cutting follows the HumanML3D/MDM loaders: a caption with ``start#end`` of ``0.0#0.0`` (``nan``
counts as 0) describes the whole motion; any other caption describes frames
``int(start*fps):int(end*fps)``, which become their own clip ``<id>_<first>_<end>`` (the end
clamped to the motion; captions with equal spans share a clip; joints and features are cut
alike). A motion with no whole-motion
caption yields only its sub-clips, as in MDM.

Lengths: clips under ``min_frames`` are skipped ("too_short"); clips with ``drop_frames`` (200,
MDM's cap) or more are skipped ("too_long"); clips longer than ``max_frames`` (196) but under
the cap are cropped to ``max_frames`` at a window start drawn from ``item_rng(seed, clip_id)``
(MDM crops a random window at every access; we crop once, reproducibly). MDM's rounding of
lengths to multiples of 4 is a training-time step and is not done here.

Bad input (missing/empty text, malformed caption line, missing/corrupt .npy, wrong shape,
NaN/inf) is skipped with a reason naming the file, or raised as `MotionInputError` with
``strict=True``. Length filters always skip, never raise.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motion.errors import MotionInputError
from motion.seeding import item_rng
from motion.skeleton import NUM_JOINTS
from motion.splits import read_ids

JOINTS_DIR = "new_joints"
FEATURES_DIR = "new_joint_vecs"
TEXTS_DIR = "texts"
SPLITS = ("train", "val", "test", "train_val", "all")
FEATURE_DIM = 263
MDM_DROP_FRAMES = 200


@dataclass
class Caption:
    """One text line: the caption, its ``word/POS`` tokens and its span in seconds (0/0: all)."""

    text: str
    tokens: list[str]
    start: float = 0.0
    end: float = 0.0

    @property
    def is_whole(self) -> bool:
        return self.start == 0.0 and self.end == 0.0


@dataclass
class HumanML3DClip:
    """A motion (or sub-clip) with its captions; ``source`` is its joints file."""

    motion_id: str
    joints: np.ndarray
    features: np.ndarray | None
    captions: list[Caption]
    source: Path


@dataclass
class SkipLog:
    """Counts of skipped items by reason, plus ``(item id, detail)`` for each skip."""

    counts: Counter[str] = field(default_factory=Counter)
    details: list[tuple[str, str]] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)

    def add(self, item_id: str, kind: str, detail: str) -> None:
        self.counts[kind] += 1
        self.details.append((item_id, detail))
        self.kinds.append(kind)

    def entries(self) -> Iterator[tuple[str, str, str]]:
        """(item id, kind, detail) of every skip, in order."""
        return ((i, k, d) for (i, d), k in zip(self.details, self.kinds))


@dataclass
class HumanML3DReadResult:
    """Clips read from a folder, the skips, and the folder's Mean/Std if present."""

    clips: list[HumanML3DClip]
    skipped: Counter[str]
    skip_details: list[tuple[str, str]]
    mean: np.ndarray | None = None
    std: np.ndarray | None = None


# --- captions and tokens -------------------------------------------------------------------

_POS_LEXICON: dict[str, tuple[str, ...]] = {
    "DET": ("a", "an", "the", "this", "that", "these", "those", "his", "her", "their", "its",
            "my", "your", "our", "each", "every", "another", "some", "any", "both", "all", "no"),
    "PRON": ("he", "she", "it", "they", "him", "them", "himself", "herself", "itself",
             "themselves", "someone", "something", "somebody", "one", "you", "i", "we"),
    "ADP": ("in", "on", "at", "to", "from", "with", "over", "under", "around", "across",
            "through", "into", "onto", "toward", "towards", "of", "for", "along", "behind",
            "by", "between", "about", "like", "off", "upon", "near", "without", "against"),
    "CCONJ": ("and", "or", "but", "nor"),
    "SCONJ": ("while", "as", "if", "until", "because", "before", "after", "than"),
    "AUX": ("is", "are", "was", "were", "be", "been", "being", "has", "have", "had", "does",
            "do", "did", "can", "will", "would", "should", "could", "may", "might"),
    "PART": ("not",),
    "NUM": ("two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "once",
            "twice"),
    "ADV": ("forward", "forwards", "backward", "backwards", "back", "away", "up", "down",
            "again", "together", "very", "slightly", "quickly", "slowly", "straight", "out",
            "sideways", "clockwise", "counterclockwise", "anticlockwise", "here", "there",
            "then"),
    "ADJ": ("big", "small", "slow", "fast", "quick", "high", "low", "other", "several",
            "few", "many", "same", "large", "little", "long", "short", "circular"),
}
_POS_OF = {word: pos for pos, words in _POS_LEXICON.items() for word in words}
_VERBS = frozenset((
    "walk", "run", "jog", "jump", "hop", "skip", "step", "stride", "march", "sit", "stand",
    "turn", "kick", "throw", "wave", "lift", "raise", "move", "bend", "squat", "crouch",
    "pick", "put", "place", "hold", "carry", "reach", "lean", "stretch", "spin", "dance",
    "climb", "lie", "get", "go", "come", "stop", "start", "look", "push", "pull", "rotate",
    "swing", "shake", "clap", "punch", "kneel", "crawl", "approach", "pace", "circle", "rise",
    "lower", "drop", "grab", "touch", "open", "close", "take", "make", "begin", "continue",
    "perform", "sway", "stumble", "limp", "shuffle", "sprint", "balance", "fall", "catch",
    "bow", "salute", "point", "stomp", "wander", "leap", "use", "rest", "return",
))
_IRREGULAR_VERBS = {
    "ran": "run", "sat": "sit", "stood": "stand", "threw": "throw", "thrown": "throw",
    "took": "take", "taken": "take", "went": "go", "gone": "go", "got": "get", "lay": "lie",
    "lain": "lie", "lying": "lie", "held": "hold", "came": "come", "began": "begin",
    "begun": "begin", "swung": "swing", "spun": "spin", "fell": "fall", "fallen": "fall",
    "knelt": "kneel", "caught": "catch", "leapt": "leap", "rose": "rise", "risen": "rise",
    "made": "make", "strode": "stride",
}
_SIDE_WORDS = ("left", "right")
_WORD = re.compile(r"[a-z]+")


def _verb_lemma(word: str) -> str | None:
    """The base form if ``word`` is an inflection of a known verb."""
    if word in _IRREGULAR_VERBS:
        return _IRREGULAR_VERBS[word]
    candidates = [word]
    for suffix in ("ing", "ed", "es", "s", "d"):
        if word.endswith(suffix) and len(word) > len(suffix) + 1:
            stem = word[: -len(suffix)]
            candidates += [stem, stem + "e"]
            if len(stem) > 2 and stem[-1] == stem[-2]:
                candidates.append(stem[:-1])  # stepped -> step, sitting -> sit
    return next((c for c in candidates if c in _VERBS), None)


def _noun_lemma(word: str) -> str:
    if word.endswith("ies") and len(word) > 4:
        return word[:-3] + "y"
    if word.endswith("s") and len(word) > 3 and not word.endswith(("ss", "us", "is")):
        return word[:-1]
    return word


def tokenize(text: str) -> list[str]:
    """HumanML3D-style ``word/POS`` tokens from a caption, with a tiny rule-based tagger.

    Mirrors HumanML3D's text processing (hyphens removed, non-alphabetic tokens dropped, nouns
    and verbs lemmatised except "left"), with closed-class word lists, a lexicon of motion
    verbs, suffix rules (-ly adverbs, -ing verbs) and "a/the + verb" read as a noun. Tags are
    Universal POS tags, the ones the HumanML3D evaluator's word vectoriser expects.
    """
    words = _WORD.findall(re.sub(r"'[a-z]*", "", text.lower().replace("-", "")))
    tagged: list[tuple[str, str]] = []
    for word in words:
        lemma = _verb_lemma(word)
        after_determiner = bool(tagged) and tagged[-1][1] in ("DET", "ADJ")
        if word in _SIDE_WORDS:
            pos, lemma = "ADJ", word
        elif word in _POS_OF:
            pos, lemma = _POS_OF[word], word
        elif lemma is not None and not after_determiner:
            pos = "VERB"
        elif word.endswith("ly"):
            pos, lemma = "ADV", word
        elif word.endswith("ing") and not after_determiner:
            pos, lemma = "VERB", word[:-3]
        else:
            pos, lemma = "NOUN", _noun_lemma(lemma or word)
        tagged.append((lemma, pos))
    # "turns left" / "to the right": a side word not followed by a noun is an adverb.
    for i, (word, pos) in enumerate(tagged):
        if word in _SIDE_WORDS and (i + 1 == len(tagged) or tagged[i + 1][1] != "NOUN"):
            tagged[i] = (word, "ADV")
    return [f"{word}/{pos}" for word, pos in tagged]


def _parse_time(value: str) -> float:
    time = float(value)
    return 0.0 if math.isnan(time) else time


def parse_caption_line(line: str, path: Path, line_number: int) -> Caption:
    """One ``caption#tokens#start#end`` line (``nan`` times read as 0, as MDM does)."""
    fields = line.rstrip("\n").split("#")
    if len(fields) != 4 or not fields[0].strip():
        raise MotionInputError(path, f"line {line_number}: expected 'caption#tokens#start#end'",
                               kind="bad_caption")
    try:
        start, end = _parse_time(fields[2]), _parse_time(fields[3])
    except ValueError:
        raise MotionInputError(path, f"line {line_number}: non-numeric start/end",
                               kind="bad_caption") from None
    if math.isinf(start) or math.isinf(end) or start < 0 or end < 0:
        raise MotionInputError(path, f"line {line_number}: bad span {start}..{end}",
                               kind="bad_caption")
    return Caption(fields[0].strip(), fields[1].split(), start, end)


def format_caption_line(caption: Caption) -> str:
    """The text-file line of a caption; tokens are generated when the caption has none."""
    if "#" in caption.text or "\n" in caption.text:
        raise ValueError(f"caption text may not contain '#' or newlines: {caption.text!r}")
    tokens = caption.tokens or tokenize(caption.text)
    return f"{caption.text}#{' '.join(tokens)}#{float(caption.start)!r}#{float(caption.end)!r}"


# --- reading -------------------------------------------------------------------------------


def read_split(root: Path, split: str) -> list[str]:
    """Ids listed in ``<root>/<split>.txt`` (blank lines ignored)."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    return read_ids(Path(root) / f"{split}.txt")


def read_normalization(root: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """``(Mean, Std)`` from ``Mean.npy``/``Std.npy``, or None when the folder has neither."""
    root = Path(root)
    paths = root / "Mean.npy", root / "Std.npy"
    if not any(p.exists() for p in paths):
        return None
    mean, std = (_load_npy(p, "normalization") for p in paths)
    for path, array in zip(paths, (mean, std)):
        if array.shape != (FEATURE_DIM,) or not np.isfinite(array).all():
            raise MotionInputError(path, f"expected finite ({FEATURE_DIM},), got {array.shape}",
                                   kind="bad_shape")
    return mean, std


def _load_npy(path: Path, what: str) -> np.ndarray:
    if not path.exists():
        raise MotionInputError(path, f"missing {what} file", kind=f"missing_{what}")
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        raise MotionInputError(path, f"corrupt or truncated .npy: {error}",
                               kind="corrupt_npy") from None
    if not np.issubdtype(array.dtype, np.number):
        raise MotionInputError(path, f"non-numeric dtype {array.dtype}", kind="bad_shape")
    return array.astype(np.float32, copy=False)


def _check_array(array: np.ndarray, shape: tuple[int | None, ...], path: Path) -> None:
    mismatch = any(s is not None and a != s for a, s in zip(array.shape, shape))
    if array.ndim != len(shape) or mismatch:
        wanted = "(" + ", ".join("T" if s is None else str(s) for s in shape) + ")"
        raise MotionInputError(path, f"expected shape {wanted}, got {array.shape}",
                               kind="bad_shape")
    if not np.isfinite(array).all():
        raise MotionInputError(path, "NaN or infinite values", kind="non_finite")


def _read_captions(path: Path, skips: SkipLog | None, motion_id: str) -> list[Caption]:
    """Valid captions of a text file; malformed lines raise (strict: ``skips`` None) or skip."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as error:
        detail = error.strerror if isinstance(error, OSError) else str(error)
        raise MotionInputError(path, f"missing or unreadable text file: {detail}",
                               kind="missing_text") from None
    captions = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            captions.append(parse_caption_line(line, path, number))
        except MotionInputError as error:
            if skips is None:
                raise
            skips.add(motion_id, error.kind, str(error))
    if not captions:
        raise MotionInputError(path, "no captions", kind="empty_text")
    return captions


def load_motion(
    root: Path, motion_id: str, skips: SkipLog | None = None
) -> tuple[np.ndarray, np.ndarray | None, list[Caption]]:
    """Validated ``(joints, features or None, captions)`` of one motion id.

    Features are required when the folder has a ``new_joint_vecs`` directory. Malformed
    caption lines are recorded in ``skips`` (or raised when it is None).

    Raises:
        MotionInputError: any bad or missing file of this motion.
    """
    root = Path(root)
    joints_path = root / JOINTS_DIR / f"{motion_id}.npy"
    joints = _load_npy(joints_path, "joints")
    _check_array(joints, (None, NUM_JOINTS, 3), joints_path)
    features = None
    if (root / FEATURES_DIR).is_dir():
        features_path = root / FEATURES_DIR / f"{motion_id}.npy"
        features = _load_npy(features_path, "features")
        _check_array(features, (len(joints), FEATURE_DIM), features_path)
    captions = _read_captions(root / TEXTS_DIR / f"{motion_id}.txt", skips, motion_id)
    return joints, features, captions


def cut_clips(
    motion_id: str,
    joints: np.ndarray,
    features: np.ndarray | None,
    captions: list[Caption],
    source: Path,
    fps: float = 20.0,
) -> list[HumanML3DClip]:
    """The whole-motion clip (if it has whole captions) and one clip per distinct sub-span."""
    spans: dict[tuple[int, int], list[Caption]] = {}
    whole = [c for c in captions if c.is_whole]
    for caption in captions:
        if not caption.is_whole:
            first = int(caption.start * fps)
            end = min(int(caption.end * fps), len(joints))
            spans.setdefault((first, end), []).append(Caption(caption.text, caption.tokens))
    clips = [HumanML3DClip(motion_id, joints, features, whole, source)] if whole else []
    for (first, end), span_captions in spans.items():
        clips.append(HumanML3DClip(
            f"{motion_id}_{first}_{end}",
            joints[first:end],
            None if features is None else features[first:end],
            span_captions,
            source,
        ))
    return clips


def _fit_length(
    clip: HumanML3DClip, min_frames: int, max_frames: int, drop_frames: int, seed: int
) -> tuple[HumanML3DClip | None, str]:
    """The clip cropped to ``max_frames`` (seeded window), or None and the skip reason."""
    length = len(clip.joints)
    if length < min_frames:
        return None, "too_short"
    if length >= drop_frames:
        return None, "too_long"
    if length <= max_frames:
        return clip, ""
    first = int(item_rng(seed, clip.motion_id).integers(0, length - max_frames + 1))
    joints = clip.joints[first : first + max_frames]
    features = None if clip.features is None else clip.features[first : first + max_frames]
    return HumanML3DClip(clip.motion_id, joints, features, clip.captions, clip.source), ""


def _motion_ids(root: Path, split: str | None, ids: Iterable[str] | None) -> list[str]:
    if split is not None and ids is not None:
        raise ValueError("give split or ids, not both")
    if ids is not None:
        return list(ids)
    if split is not None:
        return read_split(root, split)
    joints_dir = root / JOINTS_DIR
    if not joints_dir.is_dir():
        raise MotionInputError(joints_dir, "not a HumanML3D folder: no new_joints/",
                               kind="missing_joints")
    return sorted(p.stem for p in joints_dir.glob("*.npy"))


def iter_humanml3d(
    root: Path,
    split: str | None = None,
    ids: Iterable[str] | None = None,
    min_frames: int = 40,
    max_frames: int = 196,
    fps: float = 20.0,
    *,
    strict: bool = False,
    seed: int = 0,
    drop_frames: int = MDM_DROP_FRAMES,
    skips: SkipLog | None = None,
) -> Iterator[HumanML3DClip]:
    """Lazily yield the clips of a HumanML3D folder, one motion file at a time.

    Args:
        root: the folder.
        split: read the ids of ``<split>.txt``; ``ids``: read these ids; neither: every
            ``new_joints/*.npy``.
        min_frames, max_frames, drop_frames, seed: length policy (see the module docstring).
        fps: frame rate used to turn caption spans (seconds) into frames.
        strict: raise `MotionInputError` on bad input instead of skipping it.
        skips: where skips are recorded (a fresh log when None).
    """
    root = Path(root)
    if not 0 < min_frames <= max_frames < drop_frames:
        raise ValueError(f"need 0 < min_frames <= max_frames < drop_frames, got "
                         f"{min_frames}, {max_frames}, {drop_frames}")
    skips = SkipLog() if skips is None else skips
    for motion_id in _motion_ids(root, split, ids):
        try:
            joints, features, captions = load_motion(root, motion_id, None if strict else skips)
        except MotionInputError as error:
            if strict:
                raise
            skips.add(motion_id, error.kind, str(error))
            continue
        source = root / JOINTS_DIR / f"{motion_id}.npy"
        for clip in cut_clips(motion_id, joints, features, captions, source, fps):
            fitted, reason = _fit_length(clip, min_frames, max_frames, drop_frames, seed)
            if fitted is None:
                skips.add(clip.motion_id, reason, f"{source}: {len(clip.joints)} frames ({reason})")
            else:
                yield fitted


def read_humanml3d(
    root: Path,
    split: str | None = None,
    ids: Iterable[str] | None = None,
    min_frames: int = 40,
    max_frames: int = 196,
    fps: float = 20.0,
    *,
    strict: bool = False,
    seed: int = 0,
    drop_frames: int = MDM_DROP_FRAMES,
) -> HumanML3DReadResult:
    """Read a HumanML3D folder into memory (see `iter_humanml3d` for the arguments)."""
    skips = SkipLog()
    clips = list(iter_humanml3d(
        root, split, ids, min_frames, max_frames, fps,
        strict=strict, seed=seed, drop_frames=drop_frames, skips=skips,
    ))
    normalization = read_normalization(Path(root))
    mean, std = normalization if normalization is not None else (None, None)
    return HumanML3DReadResult(clips, skips.counts, skips.details, mean, std)


# --- writing -------------------------------------------------------------------------------

_SAFE_ID = re.compile(r"^[A-Za-z0-9_.-]+$")


def _check_clip(clip: HumanML3DClip) -> None:
    if not _SAFE_ID.match(clip.motion_id):
        raise ValueError(f"motion id {clip.motion_id!r} is not a safe file name")
    joints = np.asarray(clip.joints)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3) or not np.isfinite(joints).all():
        raise ValueError(f"{clip.motion_id}: joints must be finite (T, 22, 3), got {joints.shape}")
    if clip.features is not None:
        features = np.asarray(clip.features)
        if features.shape != (len(joints), FEATURE_DIM) or not np.isfinite(features).all():
            raise ValueError(f"{clip.motion_id}: features must be finite (N, {FEATURE_DIM}), "
                             f"got {features.shape}")
    if not clip.captions:
        raise ValueError(f"{clip.motion_id}: no captions")


def write_humanml3d(
    root: Path,
    clips: Iterable[HumanML3DClip],
    splits: dict[str, list[str]],
    mean: np.ndarray | None = None,
    std: np.ndarray | None = None,
) -> None:
    """Write clips in the HumanML3D layout, plus split files and optional Mean/Std.

    Captions without tokens get `tokenize` tokens. Either every clip has features or none.
    Clips are checked and written one at a time as `clips` yields them (a generator is never
    held whole); a bad clip raises ValueError and leaves the clips before it written, and the
    split files are written last, once every id they list has been written.
    """
    root = Path(root)
    for split in splits:
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    if (mean is None) != (std is None):
        raise ValueError("give both mean and std or neither")
    written: set[str] = set()
    with_features: bool | None = None
    for clip in clips:
        _check_clip(clip)
        if clip.motion_id in written:
            raise ValueError(f"duplicate motion ids ({clip.motion_id})")
        if with_features is None:
            with_features = clip.features is not None
            folders = [JOINTS_DIR, TEXTS_DIR] + ([FEATURES_DIR] if with_features else [])
            for folder in folders:
                (root / folder).mkdir(parents=True, exist_ok=True)
        elif with_features != (clip.features is not None):
            raise ValueError("either every clip has features or none")
        written.add(clip.motion_id)
        np.save(root / JOINTS_DIR / f"{clip.motion_id}.npy", np.asarray(clip.joints, np.float32))
        if clip.features is not None:
            np.save(root / FEATURES_DIR / f"{clip.motion_id}.npy",
                    np.asarray(clip.features, np.float32))
        lines = [format_caption_line(c) for c in clip.captions]
        (root / TEXTS_DIR / f"{clip.motion_id}.txt").write_text("\n".join(lines) + "\n")
    for split, split_ids in splits.items():
        unknown = sorted(set(split_ids) - written)
        if unknown:
            raise ValueError(f"split {split} lists ids that are not written: {unknown[:5]}")
    if with_features is None:  # no clips: the empty layout
        for folder in (JOINTS_DIR, TEXTS_DIR):
            (root / folder).mkdir(parents=True, exist_ok=True)
    for split, split_ids in splits.items():
        (root / f"{split}.txt").write_text("".join(f"{i}\n" for i in split_ids))
    if mean is not None and std is not None:
        np.save(root / "Mean.npy", np.asarray(mean, np.float32))
        np.save(root / "Std.npy", np.asarray(std, np.float32))
