"""Navigation pairs from Loco-3D-FRONT shards: normalised root trajectories, captions, crops.

The needed columns of a split are read once (column projection, row group by row group) into
compact arrays; floor-map crops are resampled lazily per pair and cached.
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

from contract.dataset import BuiltDataset, open_dataset
from contract.errors import DatasetError
from contract.tables import LOCO3DFRONT
from model.core.config import FloorCropConfig
from model.core.data import item_caption, pad_frames
from model.nav.floormap import RoomMap, crop_floor_map, outside_distance
from motion.root import ROOT_DIM

PAIR_COLUMNS = [
    "sample_id", "room_id", "mirrored", "texts", "num_frames", "root",
    "canonical_to_world", "start_root", "goal_root",
]
ROOM_COLUMNS = ["room_id", "mirrored", "resolution", "origin_x", "origin_z", "height", "width", "walkable"]
log = logging.getLogger(__name__)


@dataclass
class _Pairs:
    sample_ids: list[str]
    room_keys: list[tuple[str, bool]]
    texts: list[list[str]]
    lengths: np.ndarray
    offsets: np.ndarray
    roots: np.ndarray
    canonical_to_world: np.ndarray
    start: np.ndarray
    goal: np.ndarray


def _fixed_lists(batch: pa.RecordBatch, name: str, size: int) -> np.ndarray:
    """A fixed-size list column (the contract checked its size) as (rows, size)."""
    return batch.column(name).flatten().to_numpy(zero_copy_only=False).reshape(-1, size)


def _load_pairs(dataset: BuiltDataset, split: str, max_frames: int, skipped: Counter) -> _Pairs:
    parts: dict[str, list] = {k: [] for k in ("ids", "rooms", "texts", "lengths", "roots", "c2w", "start", "goal")}
    for path, batch in dataset.iter_batches("pairs", split, PAIR_COLUMNS):
        ids = batch.column("sample_id").to_pylist()
        frames = batch.column("num_frames").to_numpy(zero_copy_only=False).astype(np.int64)
        counts = batch.column("root").value_lengths().to_numpy(zero_copy_only=False)
        bad = np.flatnonzero(counts != frames * ROOT_DIM)
        if bad.size:
            i = int(bad[0])
            raise DatasetError(f"{path}: pair {ids[i]}: root has {counts[i]} values, "
                             f"expected num_frames*5 = {frames[i] * ROOT_DIM}")
        texts = batch.column("texts").to_pylist()
        too_long = (frames < 2) | (frames > max_frames)
        no_text = np.array([not t for t in texts]) & ~too_long
        for reason, flags in ((f"num_frames outside [2, {max_frames}]", too_long), ("no caption", no_text)):
            if flags.any():
                skipped[reason] += int(flags.sum())
        keep = ~(too_long | no_text)
        rows = np.flatnonzero(keep)
        roots = batch.column("root").flatten().to_numpy(zero_copy_only=False)
        parts["roots"].append(roots[np.repeat(keep, counts)].reshape(-1, ROOT_DIM))
        parts["ids"] += [ids[i] for i in rows]
        mirrored = batch.column("mirrored").to_pylist()
        room_ids = batch.column("room_id").to_pylist()
        parts["rooms"] += [(room_ids[i], bool(mirrored[i])) for i in rows]
        parts["texts"] += [texts[i] for i in rows]
        parts["lengths"].append(frames[keep])
        parts["c2w"].append(_fixed_lists(batch, "canonical_to_world", 16)[keep])
        parts["start"].append(_fixed_lists(batch, "start_root", ROOT_DIM)[keep])
        parts["goal"].append(_fixed_lists(batch, "goal_root", ROOT_DIM)[keep])
    if not parts["ids"]:
        raise DatasetError(f"{dataset.root}: no usable pairs in split {split!r} (skipped: {dict(skipped)})")
    lengths = np.concatenate(parts["lengths"])
    return _Pairs(
        sample_ids=parts["ids"],
        room_keys=parts["rooms"],
        texts=parts["texts"],
        lengths=lengths,
        offsets=np.concatenate([[0], np.cumsum(lengths)]),
        roots=np.concatenate(parts["roots"]).astype(np.float32),
        canonical_to_world=np.concatenate(parts["c2w"]).astype(np.float64).reshape(-1, 4, 4),
        start=np.concatenate(parts["start"]).astype(np.float32),
        goal=np.concatenate(parts["goal"]).astype(np.float32),
    )


def load_room_maps(dataset: BuiltDataset, keys: set[tuple[str, bool]]) -> dict[tuple[str, bool], RoomMap]:
    """Walkable maps of the rooms `keys` ((room_id, mirrored)) from the `rooms` table."""
    rooms: dict[tuple[str, bool], RoomMap] = {}
    for path, batch in dataset.iter_batches("rooms", None, ROOM_COLUMNS):
        room_ids, mirrored = batch.column("room_id").to_pylist(), batch.column("mirrored").to_pylist()
        for i, key in enumerate(zip(room_ids, map(bool, mirrored))):
            if key not in keys:
                continue
            height, width = batch.column("height")[i].as_py(), batch.column("width")[i].as_py()
            walkable = batch.column("walkable")[i].values.to_numpy(zero_copy_only=False).astype(np.uint8)
            if walkable.size != height * width:
                raise DatasetError(f"{path}: room {key}: walkable has {walkable.size} cells, expected {height}x{width}")
            rooms[key] = RoomMap(
                walkable=torch.from_numpy(walkable.reshape(height, width)),
                resolution=float(batch.column("resolution")[i].as_py()),
                origin_x=float(batch.column("origin_x")[i].as_py()),
                origin_z=float(batch.column("origin_z")[i].as_py()),
            )
    missing = keys - set(rooms)
    if missing:
        raise DatasetError(f"{dataset.root}: rooms table lacks {len(missing)} rooms used by pairs, e.g. {sorted(missing)[:3]}")
    return rooms


class NavPairDataset(Dataset):
    """Pairs of one split. Items are addressed by `(index, epoch)`; epoch None = first caption.

    Args:
        root: the Loco-3D-FRONT dataset folder (holding `manifest.json`).
        split: "train", "val" or "test".
        crop: floor-map crop config, or None to skip floor maps (scene-agnostic stages).
        max_frames: longer clips are skipped and counted in `skipped`.
        seed: global seed for the per-epoch caption choice.
        root_stats: (mean, std) to normalise with instead of the manifest's (a checkpoint's).
        floor_distance: items also carry `floor_distance`, the crop's `outside_distance` map
            (needs `crop`).
    """

    def __init__(self, root: Path, split: str, crop: FloorCropConfig | None = None,
                 max_frames: int = 196, seed: int = 0,
                 root_stats: tuple[torch.Tensor, torch.Tensor] | None = None,
                 floor_distance: bool = False) -> None:
        if floor_distance and crop is None:
            raise ValueError("floor_distance needs a floor-map crop config")
        self.source = open_dataset(root, LOCO3DFRONT)
        if not self.source.paths("pairs", split):
            raise DatasetError(f"{self.source.manifest_path}: no pairs shards for split {split!r}")
        self.skipped: Counter = Counter()
        self.pairs = _load_pairs(self.source, split, max_frames, self.skipped)
        if self.skipped:
            log.warning("%s split %r: skipped %d pairs: %s", self.source.root, split,
                        sum(self.skipped.values()), dict(self.skipped))
        if root_stats is None:
            stats = self.source.norm_stats("root")
            root_stats = (torch.from_numpy(stats.mean.astype(np.float32)), torch.from_numpy(stats.std.astype(np.float32)))
        self.mean, self.std = root_stats
        self.crop_config = crop
        self.seed = seed
        self.rooms = load_room_maps(self.source, set(self.pairs.room_keys)) if crop else {}
        self.floor_distance = floor_distance
        self._crops: dict[int, torch.Tensor] = {}
        self._distances: dict[int, torch.Tensor] = {}

    def __len__(self) -> int:
        return len(self.pairs.sample_ids)

    def normalise(self, root: torch.Tensor) -> torch.Tensor:
        """Root (..., 5) in canonical metres -> normalised."""
        return (root - self.mean) / self.std

    def crop(self, index: int) -> torch.Tensor:
        """The pair's (size, size) walkable crop in its canonical frame (cached)."""
        if index not in self._crops:
            room = self.rooms[self.pairs.room_keys[index]]
            crop = crop_floor_map(room, self.pairs.canonical_to_world[index], self.crop_config)
            self._crops[index] = crop.to(torch.uint8) if self.crop_config.interpolation == "nearest" else crop.half()
        return self._crops[index].float()

    def distance(self, index: int) -> torch.Tensor:
        """The pair's (size, size) `outside_distance` map of its crop, in metres (cached)."""
        if index not in self._distances:
            try:
                distance = outside_distance(self.crop(index), self.crop_config.resolution)
            except ValueError as error:
                raise DatasetError(f"{self.source.root}: pair {self.pairs.sample_ids[index]!r}: {error}") from None
            self._distances[index] = distance.half()
        return self._distances[index].float()

    def __getitem__(self, key: int | tuple[int, int | None]) -> dict:
        p = self.pairs
        index, text = item_caption(key, p.sample_ids, p.texts, self.seed)
        root = torch.from_numpy(p.roots[p.offsets[index]: p.offsets[index + 1]])
        item = {
            "sample_id": p.sample_ids[index],
            "text": text,
            "root": self.normalise(root),
            "start": self.normalise(torch.from_numpy(p.start[index])),
            "goal": self.normalise(torch.from_numpy(p.goal[index])),
        }
        if self.crop_config is not None:
            item["floor_map"] = self.crop(index)
        if self.floor_distance:
            item["floor_distance"] = self.distance(index)
        return item


def collate(items: list[dict], pad_to: int | None = None) -> dict:
    """Pad to the longest item (or `pad_to` frames): `root` (B, N, 5), `valid` (B, N) bool,
    `length` (B,), `start`, `goal` (B, 5), `texts`, `sample_ids`, and `floor_map` and
    `floor_distance` (B, 1, S, S) when present."""
    frames = pad_frames([it["root"] for it in items], pad_to)
    batch = {
        "root": frames["padded"],
        "valid": frames["valid"],
        "length": frames["length"],
        "start": torch.stack([it["start"] for it in items]),
        "goal": torch.stack([it["goal"] for it in items]),
        "texts": [it["text"] for it in items],
        "sample_ids": [it["sample_id"] for it in items],
    }
    for name in ("floor_map", "floor_distance"):
        if name in items[0]:
            batch[name] = torch.stack([it[name] for it in items])[:, None]
    return batch
