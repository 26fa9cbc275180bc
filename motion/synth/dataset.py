"""Write synthesized motions in the real formats: a HumanML3D folder (with mirrored `M` clips)
and SAMP-style sitting takes (BVH + JSON sidecar), readable by the project's readers."""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motion.features import features_to_joints, joints_to_features
from motion.formats.bvh import write_bvh
from motion.formats.humanml3d import JOINTS_DIR, Caption, HumanML3DClip, write_humanml3d
from motion.mirror import mirror_caption, mirror_joints, mirror_motion_id
from motion.quality import foot_skating_ratio
from motion.splits import TESMO_SAMP_TEST_TAKES
from motion.synth.locomotion import synthesize_locomotion
from motion.synth.paths import FPS
from motion.synth.sitting import synthesize_sitting_take

HUMANML3D_DIR, SAMP_DIR = "HumanML3D", "SAMP"
SAMP_OBJECTS = ("armchair", "chair_mo", "highstool", "reebokstep")
TEST_TAKE_STRIDE = 20
# Deterministic split by id hash: ~80% train, 5% val, 15% test (mirrors follow their original).
SPLIT_BOUNDS = (("train", 0.80), ("val", 0.85), ("test", 1.0))


@dataclass(frozen=True)
class SynthConfig:
    """What `write_synthetic_dataset` writes (`python -m pipelines synth`).

    Args:
        out: output folder (gets HumanML3D/ and SAMP/).
        clips: locomotion clips (each also written mirrored).
        takes: sitting takes (BVH + JSON sidecar).
        seed: global seed.
        workers: processes.
    """

    out: Path
    clips: int = 100
    takes: int = 4
    seed: int = 0
    workers: int = 1


@dataclass(frozen=True)
class SynthSummary:
    """What a synth run wrote."""

    clips: int
    mirrored: int
    takes: int
    split_sizes: dict[str, int]
    locomotion_frames: int
    take_seconds: float
    mean_foot_skating: float
    max_foot_skating: float


def clip_id(index: int) -> str:
    """HumanML3D-style six-digit id."""
    return f"{index:06d}"


def take_id(index: int) -> str:
    """Sitting take id, named as SAMP names its takes (`<object><number>`): TeSMo's test takes
    (`motion.splits.TESMO_SAMP_TEST_TAKES`) at indices 2, 22, 42, 62 (SAMP has 4 in 80), so
    that a source of 3 or more takes has test takes under the default split rule; the other
    indices cycle through the objects' numbers, skipping the test names."""
    if index % TEST_TAKE_STRIDE == 2 and index // TEST_TAKE_STRIDE < len(TESMO_SAMP_TEST_TAKES):
        return TESMO_SAMP_TEST_TAKES[index // TEST_TAKE_STRIDE]
    others = (f"{obj}{n:03d}" for n in itertools.count(1) for obj in SAMP_OBJECTS)
    others = (name for name in others if name not in TESMO_SAMP_TEST_TAKES)
    tests_before = min(len(TESMO_SAMP_TEST_TAKES), (index + TEST_TAKE_STRIDE - 3) // TEST_TAKE_STRIDE)
    return next(itertools.islice(others, index - tests_before, None))


def take_seed_key(index: int) -> str:
    """What the take at `index` is seeded by: its index, as when takes were named sitNNN, so the
    SAMP-style names changed no motion (the test take at index 2 keeps the seat heights that its
    split's chairs fit)."""
    return f"sit{index:03d}"


def split_of(motion_id: str) -> str:
    """The split of an (unmirrored) id, from a stable hash."""
    digest = hashlib.sha256(motion_id.encode("utf-8")).digest()
    u = int.from_bytes(digest[:8], "little") / 2**64
    return next(name for name, bound in SPLIT_BOUNDS if u < bound)


def _humanml3d_clip(motion_id: str, joints: np.ndarray, captions: list[str]) -> HumanML3DClip:
    """Features from joints, and the stored joints recovered from the features (as HumanML3D)."""
    features = joints_to_features(joints)
    return HumanML3DClip(
        motion_id=motion_id, joints=features_to_joints(features), features=features,
        captions=[Caption(text, []) for text in captions],
        source=Path(HUMANML3D_DIR, JOINTS_DIR, f"{motion_id}.npy"),
    )


def locomotion_items(index: int, seed: int) -> tuple[HumanML3DClip, HumanML3DClip, float]:
    """One clip, its mirror and its foot-skating ratio."""
    cid = clip_id(index)
    clip = synthesize_locomotion(cid, seed)
    original = _humanml3d_clip(cid, clip.joints, clip.captions)
    mirrored = _humanml3d_clip(mirror_motion_id(cid), mirror_joints(clip.joints),
                               [mirror_caption(c) for c in clip.captions])
    return original, mirrored, foot_skating_ratio(clip.joints)


def write_take(index: int, seed: int, samp_dir: Path) -> float:
    """Write one sitting take's BVH and sidecar; returns its duration in seconds."""
    tid = take_id(index)
    take = synthesize_sitting_take(tid, seed, seed_key=take_seed_key(index))
    write_bvh(samp_dir / f"{tid}.bvh", take.local_rotations, take.root_positions, FPS)
    (samp_dir / f"{tid}.json").write_text(json.dumps(take.sidecar, indent=1))
    return len(take.joints) / FPS


def write_synthetic_dataset(config: SynthConfig) -> SynthSummary:
    """Synthesize `config.clips` locomotion clips and `config.takes` sitting takes into
    `config.out/HumanML3D` and `config.out/SAMP`; results do not depend on `workers`.

    Clips are written as they are synthesized (in id order), so memory does not grow with
    `config.clips`."""
    out = Path(config.out)
    samp_dir = out / SAMP_DIR
    samp_dir.mkdir(parents=True, exist_ok=True)
    indices = range(config.clips)
    seeds = [config.seed] * config.clips
    take_indices = range(config.takes)
    splits: dict[str, list[str]] = {name: [] for name, _ in SPLIT_BOUNDS}
    for index in indices:
        original = clip_id(index)
        splits[split_of(original)] += [original, mirror_motion_id(original)]
    splits["train_val"] = splits["train"] + splits["val"]
    splits["all"] = [c for index in indices for c in (clip_id(index), mirror_motion_id(clip_id(index)))]
    frames, skating = [], []

    def clips(items: Iterable[tuple[HumanML3DClip, HumanML3DClip, float]]) -> Iterator[HumanML3DClip]:
        for original, mirrored, skating_ratio in items:
            frames.append(len(original.joints) + 1)
            skating.append(skating_ratio)
            yield original
            yield mirrored

    if config.workers > 1:
        with ProcessPoolExecutor(config.workers) as pool:
            write_humanml3d(out / HUMANML3D_DIR, clips(pool.map(locomotion_items, indices, seeds, chunksize=16)),
                            splits)
            durations = list(pool.map(write_take, take_indices, [config.seed] * config.takes,
                                      [samp_dir] * config.takes))
    else:
        write_humanml3d(out / HUMANML3D_DIR, clips(map(locomotion_items, indices, seeds)), splits)
        durations = [write_take(i, config.seed, samp_dir) for i in take_indices]
    ratios = np.array(skating) if skating else np.zeros(1)
    return SynthSummary(
        clips=config.clips, mirrored=config.clips, takes=len(durations),
        split_sizes={k: len(v) for k, v in splits.items()},
        locomotion_frames=int(sum(frames)),
        take_seconds=round(float(sum(durations)), 2),
        mean_foot_skating=round(float(ratios.mean()), 5),
        max_foot_skating=round(float(ratios.max()), 5),
    )
