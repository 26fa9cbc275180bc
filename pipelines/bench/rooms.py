"""Benchmarks of Loco-3D-FRONT rooms: reading + rasterising procedural houses, and placing clips
(vectorised placement against a shapely point-in-polygon loop)."""

from __future__ import annotations

import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Point

from loco3dfront.floormap import RoomRasterConfig, rasterize_rooms
from loco3dfront.front import iter_rooms
from loco3dfront.placement import Placement, PlacementConfig, place_in_room
from loco3dfront.procedural import ProceduralConfig, generate_dataset
from loco3dfront.procedural.dataset import FRONT_DIR, FUTURE_DIR
from loco3dfront.render import shadow_outlines
from motion.features import features_to_joints, joints_to_features
from motion.geometry import rigid_transform, transform_points
from motion.skeleton import FOOT_JOINTS
from motion.synth.locomotion import synthesize_locomotion


def bench_rooms(houses: int = 8, seed: int = 0, data_dir: Path | None = None, config: RoomRasterConfig = RoomRasterConfig()) -> dict[str, float]:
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


def _walkable_polygon(room, margin: float):
    """Floor minus blocking furniture shadows, shrunk by the margin (the first thing one writes)."""
    blocked = [shapely.Polygon(ring) for item in room.furniture if item.blocks_walking
               for ring in shadow_outlines(item.mesh())]
    return room.floor.difference(shapely.union_all(blocked)).buffer(-margin)


def _loop_foot_check(polygon, feet: np.ndarray, yaw: float, tx: float, tz: float) -> bool:
    """Every foot point (M, 3) of every frame, placed, inside the polygon, one shapely call at a time."""
    for x, _, z in transform_points(rigid_transform(yaw, (tx, 0.0, tz)), feet):
        if not polygon.contains(Point(x, z)):
            return False
    return True


def bench_placement(houses: int = 6, clips: int = 6, seed: int = 0, loop_candidates: int = 300) -> dict[str, float]:
    """Vectorised placement of 196-frame clips vs a shapely point-in-polygon loop on the same rooms.

    Returns candidates evaluated/s and accepted placements/s of `place_in_room`, the loop's
    candidates/s on random (yaw, translation) candidates, and the speedup in candidates/s.
    """
    # The longest of a pool of synthesized clips (the synthesizer's maximum is 196 frames).
    pool = sorted((synthesize_locomotion(f"bench{k:04d}", seed).joints for k in range(10 * clips)),
                  key=len, reverse=True)
    motions = [features_to_joints(joints_to_features(j)) for j in pool[:clips]]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        generate_dataset(root, houses, seed, ProceduralConfig())
        rooms = list(rasterize_rooms(iter_rooms(root / FRONT_DIR, root / FUTURE_DIR, room_types=None),
                                     RoomRasterConfig(), Counter()))
        config = PlacementConfig()
        start = time.perf_counter()
        evaluated = accepted = attempts = 0
        for i, joints in enumerate(motions):
            for j, (_, floor_map) in enumerate(rooms):
                result = place_in_room(joints, floor_map, np.random.default_rng([seed, i, j]), config)
                evaluated += result.candidates_evaluated
                accepted += isinstance(result, Placement)
                attempts += 1
        fast_seconds = time.perf_counter() - start
        rng = np.random.default_rng(seed)
        polygons = [_walkable_polygon(room, config.foot_margin) for room, _ in rooms]
        start = time.perf_counter()
        loop_valid = 0
        for n in range(loop_candidates):
            room_index = n % len(rooms)
            (x0, z0, x1, z1) = rooms[room_index][0].floor.bounds
            foot = motions[n % len(motions)][:, FOOT_JOINTS].reshape(-1, 3)
            loop_valid += _loop_foot_check(polygons[room_index], foot, rng.uniform(0, 2 * np.pi),
                                           rng.uniform(x0, x1), rng.uniform(z0, z1))
        loop_seconds = time.perf_counter() - start
    fast_rate = evaluated / fast_seconds
    loop_rate = loop_candidates / loop_seconds
    return {
        "clips": float(clips), "frames_per_clip": float(np.mean([len(m) for m in motions])),
        "rooms": float(len(rooms)),
        "attempts": float(attempts), "accepted": float(accepted), "seconds": fast_seconds,
        "seconds_per_attempt": fast_seconds / attempts,
        "candidates_evaluated_per_s": fast_rate,
        "accepted_placements_per_s": accepted / fast_seconds,
        "loop_candidates": float(loop_candidates), "loop_seconds": loop_seconds,
        "loop_candidates_per_s": loop_rate, "loop_valid": float(loop_valid),
        "speedup_candidates_per_s": fast_rate / loop_rate,
    }
