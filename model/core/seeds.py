"""Seeds of the model's randomness: one noise generator per sample, one seed per training step,
each a pure function of (seed, item), so results do not depend on batching or resumes."""

from __future__ import annotations

import numpy as np
import torch

from motion.seeding import item_seed_sequence


def generators(seed: int, sample_ids: list[str]) -> list[torch.Generator]:
    """One noise generator per sample, seeded by (seed, sample_id): a sample's noise does not
    depend on its batch."""
    return [torch.Generator().manual_seed(int(item_seed_sequence(seed, sid).generate_state(1)[0]))
            for sid in sample_ids]


def step_seed(seed: int, rank: int, step: int) -> int:
    """A 63-bit seed for one rank's step."""
    return int(np.random.SeedSequence([seed, rank, step]).generate_state(2, np.uint64)[0] >> np.uint64(1))
