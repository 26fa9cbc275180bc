"""Whole-body motions for the full-body model (paper §3.3-3.4): 268-d interaction vectors.

The base is trained without objects on a mix of the two datasets: the Loco-3D-FRONT motions, one
row per motion (the `pairs` table holds each motion once per room, with the same canonical
features), and the SAMP augmentation's sitting segments. A motion's vector is
`[x, y, z, sin θ, cos θ]` of the pelvis in its canonical frame + the 263 HumanML3D features
(`motion.root.interaction_vector`); the pairs' stored `root` (`[x, y, z, cos θ, sin θ]`) gives its
first five values.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import torch
from torch.utils.data import Dataset

from contract.dataset import open_dataset
from contract.errors import DatasetError
from contract.tables import LOCO3DFRONT, SAMPAUG
from model.core.data import item_caption, pad_frames
from motion.features import FEATURE_DIM
from motion.root import INTERACTION_DIM, ROOT_DIM

PAIR_COLUMNS = ["sample_id", "motion_id", "texts", "num_frames", "root", "features"]
INTERACTION_COLUMNS = ["sample_id", "texts", "num_frames", "interaction"]
# Channels that are constant over the training frames (e.g. some procedural rot6d entries) would
# get a zero std; they are normalised by this floor instead, as MDM's std has no zeros on real data.
MIN_STD = 1e-2
log = logging.getLogger(__name__)


@dataclass
class Motions:
    """Variable-length motions stored back to back: `vectors[offsets[i]:offsets[i + 1]]`."""

    sample_ids: list[str]
    texts: list[list[str]]
    lengths: np.ndarray
    offsets: np.ndarray
    vectors: np.ndarray
    sources: list[str]


def _frames(batch: pa.RecordBatch, column: str, width: int) -> list[np.ndarray]:
    """Each row's (num_frames, width) array of a list column, without Python lists."""
    values = batch.column(column).flatten().to_numpy().reshape(-1, width)
    return np.split(values, np.cumsum(batch.column("num_frames").to_numpy())[:-1])


def _pairs_motions(folder: Path, split: str, max_frames: int, skipped: Counter) -> tuple[list, list, list]:
    """(ids, texts, vectors) of the split's motions, one per `motion_id` (its first pair); the
    other pairs of a motion (its other rooms) are dropped before their arrays are converted."""
    dataset = open_dataset(folder, LOCO3DFRONT)
    seen: set[str] = set()
    ids, texts, vectors = [], [], []
    for _, batch in dataset.iter_batches("pairs", split, PAIR_COLUMNS):
        first = []
        for motion_id in batch.column("motion_id").to_pylist():
            first.append(motion_id not in seen)
            seen.add(motion_id)
        batch = batch.filter(pa.array(first))
        rows = batch.select(["motion_id", "texts", "num_frames"]).to_pylist()
        for row, root, features in zip(rows, _frames(batch, "root", ROOT_DIM), _frames(batch, "features", FEATURE_DIM)):
            if not _usable(row, max_frames, skipped):
                continue
            ids.append(row["motion_id"])
            texts.append(row["texts"])
            vectors.append(np.concatenate([root[:, :3], root[:, 4:5], root[:, 3:4], features], axis=1))
    return ids, texts, vectors


def _interaction_motions(folder: Path, split: str, max_frames: int, skipped: Counter) -> tuple[list, list, list]:
    """(ids, texts, vectors) of the split's sitting segments."""
    dataset = open_dataset(folder, SAMPAUG)
    ids, texts, vectors = [], [], []
    for _, batch in dataset.iter_batches("interactions", split, INTERACTION_COLUMNS):
        rows = batch.select(["sample_id", "texts", "num_frames"]).to_pylist()
        for row, vector in zip(rows, _frames(batch, "interaction", INTERACTION_DIM)):
            if not _usable(row, max_frames, skipped):
                continue
            ids.append(row["sample_id"])
            texts.append(row["texts"])
            vectors.append(vector)
    return ids, texts, vectors


def _usable(row: dict, max_frames: int, skipped: Counter) -> bool:
    if not 2 <= row["num_frames"] <= max_frames:
        skipped[f"num_frames outside [2, {max_frames}]"] += 1
        return False
    if not row["texts"]:
        skipped["no caption"] += 1
        return False
    return True


def load_motions(loco3dfront: Path | None, sampaug: Path | None, split: str, max_frames: int,
                 skipped: Counter) -> Motions:
    """The split's motions of the given dataset folders (either may be None)."""
    ids, texts, vectors, sources = [], [], [], []
    for folder, read, name in ((loco3dfront, _pairs_motions, LOCO3DFRONT), (sampaug, _interaction_motions, SAMPAUG)):
        if folder is None:
            continue
        got = read(Path(folder), split, max_frames, skipped)
        ids += got[0]
        texts += got[1]
        vectors += got[2]
        sources += [name] * len(got[0])
    if not ids:
        raise DatasetError(f"no usable motions of split {split!r} in {[str(f) for f in (loco3dfront, sampaug) if f]} "
                           f"(skipped: {dict(skipped)})")
    lengths = np.array([len(v) for v in vectors], dtype=np.int64)
    return Motions(ids, texts, lengths, np.concatenate([[0], np.cumsum(lengths)]),
                   np.concatenate(vectors).astype(np.float32), sources)


def motion_stats(motions: Motions) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-channel mean and std (floored at `MIN_STD`) over all frames of `motions`."""
    frames = motions.vectors.astype(np.float64)
    mean, std = frames.mean(axis=0), np.maximum(frames.std(axis=0), MIN_STD)
    return torch.from_numpy(mean.astype(np.float32)), torch.from_numpy(std.astype(np.float32))


class BodyMotionDataset(Dataset):
    """Whole-body motions of one split, normalised. Items are addressed by `(index, epoch)`
    (epoch None = first caption) as `model.nav.data.NavPairDataset`'s.

    Args:
        loco3dfront, sampaug: the dataset folders to read (either may be None).
        split: "train", "val" or "test".
        max_frames: longer motions are skipped and counted in `skipped`.
        seed: global seed for the per-epoch caption choice.
        stats: (mean, std) (268,) to normalise with instead of this split's own (a checkpoint's).
    """

    def __init__(self, loco3dfront: Path | None, sampaug: Path | None, split: str, max_frames: int = 196,
                 seed: int = 0, stats: tuple[torch.Tensor, torch.Tensor] | None = None) -> None:
        self.skipped: Counter = Counter()
        self.motions = load_motions(loco3dfront, sampaug, split, max_frames, self.skipped)
        if self.skipped:
            log.warning("split %r: skipped %d motions: %s", split, sum(self.skipped.values()), dict(self.skipped))
        self.mean, self.std = stats if stats is not None else motion_stats(self.motions)
        self.seed = seed

    @property
    def lengths(self) -> np.ndarray:
        return self.motions.lengths

    def __len__(self) -> int:
        return len(self.motions.sample_ids)

    def __getitem__(self, key: int | tuple[int, int | None]) -> dict:
        m = self.motions
        index, text = item_caption(key, m.sample_ids, m.texts, self.seed)
        vector = torch.from_numpy(m.vectors[m.offsets[index]: m.offsets[index + 1]])
        return {"sample_id": m.sample_ids[index], "text": text, "motion": (vector - self.mean) / self.std}


def body_collate(items: list[dict], pad_to: int | None = None) -> dict:
    """Pad to the longest item (or `pad_to` frames): `motion` (B, N, 268), `valid` (B, N) bool,
    `length` (B,), `texts`, `sample_ids`."""
    frames = pad_frames([it["motion"] for it in items], pad_to)
    return {"motion": frames["padded"], "valid": frames["valid"], "length": frames["length"],
            "texts": [it["text"] for it in items], "sample_ids": [it["sample_id"] for it in items]}


class ObjectInteractionDataset(BodyMotionDataset):
    """The SAMP augmentation's segments with their chair: items also carry `bps_object` (K,)
    and `bps_center` (3,), K the first `basis_points` of the manifest's basis (`self.basis`), and
    where the chair is: `chair_index` (into `self.model_ids`), `canonical_to_chair` (4, 4), the
    map from the item's canonical frame into its chair's model space, and `chair_scale`, the
    model-to-world scale (model-space distances times it are metres)."""

    def __init__(self, sampaug: Path, split: str, basis_points: int, max_frames: int = 196, seed: int = 0,
                 stats: tuple[torch.Tensor, torch.Tensor] | None = None) -> None:
        super().__init__(None, sampaug, split, max_frames, seed, stats)
        source = open_dataset(sampaug, SAMPAUG)
        basis = np.asarray(source.manifest.extra["bps"]["basis"], dtype=np.float32)
        if basis_points > len(basis):
            raise DatasetError(f"{source.manifest_path}: the BPS basis has {len(basis)} points, the model reads "
                               f"{basis_points} (object.basis_points)")
        self.basis = basis[:basis_points]
        self.future = source.source_folder("future")
        table = source.table("interactions", split, columns=["sample_id", "bps_object", "bps_center", "model_id",
                                                              "object_to_world", "canonical_to_world"])
        rows = {row["sample_id"]: row for row in table.to_pylist()}
        items = [rows[i] for i in self.motions.sample_ids]
        self.bps_object = np.stack([np.asarray(r["bps_object"][:basis_points], np.float32) for r in items])
        self.bps_center = np.stack([np.asarray(r["bps_center"], np.float32) for r in items])
        self.model_ids = sorted({r["model_id"] for r in items})
        self.chair_index = np.array([self.model_ids.index(r["model_id"]) for r in items], np.int64)
        to_world = np.stack([np.asarray(r["object_to_world"], np.float64).reshape(4, 4) for r in items])
        canonical = np.stack([np.asarray(r["canonical_to_world"], np.float64).reshape(4, 4) for r in items])
        self.canonical_to_chair = (np.linalg.inv(to_world) @ canonical).astype(np.float32)
        self.chair_scale = np.cbrt(np.abs(np.linalg.det(to_world[:, :3, :3]))).astype(np.float32)

    def __getitem__(self, key: int | tuple[int, int | None]) -> dict:
        item = super().__getitem__(key)
        index = key[0] if isinstance(key, tuple) else key
        return {**item, "bps_object": torch.from_numpy(self.bps_object[index]),
                "bps_center": torch.from_numpy(self.bps_center[index]),
                "chair_index": int(self.chair_index[index]),
                "canonical_to_chair": torch.from_numpy(self.canonical_to_chair[index]),
                "chair_scale": float(self.chair_scale[index])}


def object_collate(items: list[dict], pad_to: int | None = None) -> dict:
    """`body_collate` plus `bps_object` (B, K), `bps_center` (B, 3), `chair_index` (B,),
    `canonical_to_chair` (B, 4, 4) and `chair_scale` (B,)."""
    batch = body_collate(items, pad_to)
    for name in ("bps_object", "bps_center", "canonical_to_chair"):
        batch[name] = torch.stack([it[name] for it in items])
    batch["chair_index"] = torch.tensor([it["chair_index"] for it in items])
    batch["chair_scale"] = torch.tensor([it["chair_scale"] for it in items])
    return batch
