"""Per-item random generators seeded from (global seed, item id).

Results then depend only on the seed and the item, never on worker count or scheduling.
"""

from __future__ import annotations

import hashlib

import numpy as np


def item_seed_sequence(global_seed: int, item_id: str) -> np.random.SeedSequence:
    """A SeedSequence from the global seed and a stable 128-bit hash of the item id."""
    digest = hashlib.sha256(item_id.encode("utf-8")).digest()
    words = [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4)]
    return np.random.SeedSequence([int(global_seed) & 0xFFFFFFFF, *words])


def item_rng(global_seed: int, item_id: str) -> np.random.Generator:
    """The numpy Generator for one item."""
    return np.random.default_rng(item_seed_sequence(global_seed, item_id))
