"""The jobs of one stage (sampling a split, lifting it, generating interactions), run one after
another or in worker processes, with one tqdm bar over their items.

A job is a call `function(*args, progress=...)`; the function reports the items it finishes as
it goes (e.g. after every batch) by calling `progress(count)`. In worker processes the counts
travel to the parent's bar through a queue.
"""

from __future__ import annotations

import multiprocessing
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from tqdm import tqdm


@dataclass(frozen=True)
class Job:
    """One call of `function(*args, progress=...)` that reports `items` in all."""

    function: Callable[..., Any]
    args: tuple
    items: int


class _QueueProgress:
    """A progress callback that worker processes can be handed (it pickles): counts onto a queue."""

    def __init__(self, queue: Any) -> None:
        self.queue = queue

    def __call__(self, count: int) -> None:
        self.queue.put(count)


def _drain(queue: Any, bar: tqdm) -> None:
    while (count := queue.get()) is not None:
        bar.update(count)


def run_jobs(jobs: Sequence[Job], workers: int, desc: str, unit: str, enabled: bool = True) -> None:
    """Run `jobs` (in `workers` processes when > 1) under one bar of their items."""
    # `delay`: a stage that fails or ends within seconds prints no bar.
    with tqdm(total=sum(job.items for job in jobs), desc=desc, unit=unit, disable=not enabled, delay=2) as bar:
        if workers == 1 or len(jobs) <= 1:
            for job in jobs:
                job.function(*job.args, progress=bar.update)
            return
        with multiprocessing.Manager() as manager, ProcessPoolExecutor(min(workers, len(jobs))) as pool:
            queue = manager.Queue()
            reader = threading.Thread(target=_drain, args=(queue, bar), daemon=True)
            reader.start()
            try:
                for future in [pool.submit(job.function, *job.args, progress=_QueueProgress(queue)) for job in jobs]:
                    future.result()
            finally:
                queue.put(None)
                reader.join()
