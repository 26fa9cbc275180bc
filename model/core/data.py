"""What every training set of the model shares: the caption shown per item and epoch, frame
padding, and the step-indexed batch sampler (resumable runs see the same data)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Iterator

import numpy as np
import torch
from torch.utils.data import Sampler

from motion.seeding import item_rng

# Called with the number of items a loop just finished (e.g. a tqdm bar's `update`).
Progress = Callable[[int], object]


def caption_index(seed: int, sample_id: str, epoch: int, num_texts: int) -> int:
    """Which of a pair's captions it shows in `epoch` (seeded per item and epoch)."""
    return int(item_rng(seed, f"{sample_id}#epoch{epoch}").integers(num_texts))


def item_caption(key: int | tuple[int, int | None], sample_ids: list[str], texts: list[list[str]],
                 seed: int) -> tuple[int, str]:
    """(index, caption) of a dataset key `index` or `(index, epoch)`: the first caption without
    an epoch, else `caption_index`'s."""
    index, epoch = key if isinstance(key, tuple) else (key, None)
    options = texts[index]
    return index, options[0] if epoch is None else options[caption_index(seed, sample_ids[index], epoch, len(options))]


def pad_frames(sequences: list[torch.Tensor], pad_to: int | None = None) -> dict:
    """(N_i, D) sequences zero-padded to the longest (or `pad_to` frames): `padded` (B, N, D),
    `valid` (B, N) bool and `length` (B,)."""
    lengths = torch.tensor([s.shape[0] for s in sequences])
    padded = torch.nn.utils.rnn.pad_sequence(sequences, batch_first=True)
    if pad_to is not None and pad_to > padded.shape[1]:
        padded = torch.nn.functional.pad(padded, (0, 0, 0, pad_to - padded.shape[1]))
    return {"padded": padded, "valid": torch.arange(padded.shape[1])[None] < lengths[:, None], "length": lengths}


class StepBatchSampler(Sampler):
    """Batches of `(index, epoch)` as a pure function of the step, so a resumed run sees the
    same data as an uninterrupted one.

    Each epoch is a seeded permutation; rank r of `world` takes every world-th element (the
    remainder of an epoch that does not split evenly is dropped). With `lengths` and
    `bucket_batches` k > 0, each window of k batches of an epoch is sorted by length and the
    epoch's batches are shuffled, so a batch pads to similar lengths (epochs then drop their
    last incomplete batch, which keeps batches aligned with the sorted windows).
    """

    def __init__(self, num_items: int, batch_size: int, seed: int, start_step: int = 0,
                 rank: int = 0, world: int = 1, lengths: np.ndarray | None = None,
                 bucket_batches: int = 0) -> None:
        self.per_rank = num_items // world
        if bucket_batches > 0:
            if lengths is None or len(lengths) != num_items:
                raise ValueError("length bucketing needs one length per item")
            self.per_rank -= self.per_rank % batch_size
        if self.per_rank == 0:
            raise ValueError(f"{num_items} items cannot be shared by {world} ranks in batches of {batch_size}")
        self.num_items, self.batch_size, self.seed = num_items, batch_size, seed
        self.step, self.rank, self.world = start_step, rank, world
        self.lengths, self.bucket_batches = lengths, bucket_batches
        self._epoch_cache: tuple[int, np.ndarray] | None = None

    def _epoch_indices(self, epoch: int) -> np.ndarray:
        if self._epoch_cache is None or self._epoch_cache[0] != epoch:
            rng = np.random.default_rng([self.seed, epoch])
            indices = rng.permutation(self.num_items)[self.rank::self.world][: self.per_rank]
            if self.bucket_batches > 0:
                window = self.bucket_batches * self.batch_size
                indices = np.concatenate([
                    chunk[np.argsort(self.lengths[chunk], kind="stable")]
                    for chunk in np.split(indices, np.arange(window, len(indices), window))
                ])
                batches = indices.reshape(-1, self.batch_size)
                indices = batches[rng.permutation(len(batches))].ravel()
            self._epoch_cache = (epoch, indices)
        return self._epoch_cache[1]

    def batch(self, step: int) -> list[tuple[int, int]]:
        """The batch this rank trains on at `step`."""
        positions = range(step * self.batch_size, (step + 1) * self.batch_size)
        return [
            (int(self._epoch_indices(pos // self.per_rank)[pos % self.per_rank]), pos // self.per_rank)
            for pos in positions
        ]

    def __iter__(self) -> Iterator[list[tuple[int, int]]]:
        step = self.step
        while True:
            yield self.batch(step)
            step += 1
