"""Benchmark: rooms per second for reading + rasterising procedural houses."""

from __future__ import annotations

import tempfile
import time
from collections import Counter
from pathlib import Path

from loco3dfront.floormap import FloorMapConfig, rasterize_rooms
from loco3dfront.front import iter_rooms
from loco3dfront.procedural import ProceduralConfig, generate_dataset
from loco3dfront.procedural.dataset import FRONT_DIR, FUTURE_DIR


def bench_rooms(houses: int = 8, seed: int = 0, data_dir: Path | None = None, config: FloorMapConfig = FloorMapConfig()) -> dict[str, float]:
    """Generate `houses` procedural houses (untimed), then time reading and rasterising all rooms.

    Args:
        houses: procedural houses to build.
        seed: generator seed.
        data_dir: where to build them (a temporary folder when None).
        config: floor-map settings.
    Returns:
        {"rooms", "seconds", "rooms_per_s", "seconds_per_room", "skipped"}.
    """
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(data_dir) if data_dir is not None else Path(tmp)
        generate_dataset(root, houses, seed, ProceduralConfig())
        start = time.perf_counter()
        scan = iter_rooms(root / FRONT_DIR, root / FUTURE_DIR, room_types=None, min_area=0.0)
        failures: Counter[str] = Counter()
        rooms = sum(1 for _ in rasterize_rooms(scan, config, failures))
        seconds = time.perf_counter() - start
    return {
        "rooms": float(rooms),
        "seconds": seconds,
        "rooms_per_s": rooms / seconds if seconds > 0 else float("inf"),
        "seconds_per_room": seconds / rooms if rooms else float("nan"),
        "skipped": float(sum(scan.skips.values()) + sum(failures.values())),
    }
