"""Benchmark of `generate` on trained runs (`python -m pipelines bench-generate`): seconds per
motion with model loading apart, and the report's metrics, at each respaced step count, on the
same rooms, seats, starts and seeds.

The rooms are the first `motions` rooms (house files in name order) whose seat `generate`
accepts (a seat, a free approach, a start within reach); the refused ones are counted.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from loco3dfront.front import read_house
from pipelines.checks import UsageError
from pipelines.generation.run import (
    GenerateConfig,
    check_checkpoints,
    check_inputs,
    generate,
    load_models,
    stage_checkpoints,
)
from pipelines.generation.scene import is_seating

NAV_TEXT = "a person walks to the chair"
INTERACT_TEXT = "a person sits down on the chair"


def seated_rooms(runs: Path, front: Path, future: Path, motions: int) -> tuple[list[GenerateConfig], int]:
    """Configs (no output folder yet) of the first `motions` rooms `generate` accepts, and how
    many rooms with seating it refused on the way."""
    accepted, refused = [], 0
    for house in sorted(Path(front).glob("*.json")):
        for room in read_house(house, future).rooms:
            if len(accepted) == motions:
                return accepted, refused
            if not any(is_seating(item) for item in room.furniture):
                continue
            cfg = GenerateConfig(runs, house, future, room.room_id, NAV_TEXT, INTERACT_TEXT, Path("unused"),
                                 video=False, threads=1)
            try:
                check_inputs(cfg)
            except UsageError:
                refused += 1
                continue
            accepted.append(cfg)
    return accepted, refused


def _numbers(tree: dict, prefix: str = "") -> dict[str, float]:
    """The numeric leaves of a nested report dict, keys joined by dots (booleans as 0/1)."""
    flat: dict[str, float] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_numbers(value, f"{name}."))
        elif isinstance(value, (bool, int, float)):
            flat[name] = float(value)
    return flat


def bench_generate(runs: Path, front: Path, future: Path, motions: int = 3,
                   step_counts: tuple[int, ...] = (1000, 50), seed: int = 0) -> dict:
    """Per step count: each motion's seconds and metrics, and their means."""
    checkpoints = stage_checkpoints(Path(runs))  # first: a missing or refused run is not a refused room
    check_checkpoints(checkpoints)
    configs, refused = seated_rooms(runs, front, future, motions)
    if not configs:
        raise UsageError(f"--front {front}: no room with a seat that generate accepts")
    start = time.perf_counter()
    models = load_models(checkpoints)
    result: dict = {"runs": str(runs), "motions": len(configs), "refused_rooms": refused, "seed": seed,
                    "model_loading_s": time.perf_counter() - start, "rooms": [c.room for c in configs]}
    with tempfile.TemporaryDirectory() as tmp:
        for steps in step_counts:
            rows = []
            for index, base in enumerate(configs):
                cfg = GenerateConfig(**{**vars(base), "steps": steps, "seed": seed,
                                        "out": Path(tmp) / f"{steps}_{index}"})
                report = generate(cfg, load=lambda _: models)
                rows.append({"room": cfg.room, "num_frames": report["num_frames"],
                             **_numbers({"seconds": report["seconds"], "metrics": report["metrics"]})})
            keys = [k for k in rows[0] if k not in ("room", "num_frames") and all(k in r for r in rows)]
            result[f"{steps}_steps"] = {"mean": {k: float(np.mean([r[k] for r in rows])) for k in keys},
                                        "per_motion": rows}
    return result
