"""A tqdm bar over shards that also shows items per second."""

from __future__ import annotations

import time
from types import TracebackType

from tqdm import tqdm


class ShardProgress:
    """Counts finished shards (bar) and their items (rate); `enabled=False` prints nothing."""

    def __init__(self, total: int, done: int, desc: str, enabled: bool = True) -> None:
        self._bar = tqdm(total=total, initial=done, desc=desc, unit="shard", disable=not enabled)
        self._items = 0
        self._start = time.perf_counter()

    def shard_done(self, num_items: int) -> None:
        self._items += num_items
        elapsed = max(time.perf_counter() - self._start, 1e-9)
        self._bar.set_postfix_str(f"{self._items / elapsed:.1f} items/s", refresh=False)
        self._bar.update(1)

    def __enter__(self) -> ShardProgress:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._bar.close()
