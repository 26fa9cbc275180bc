"""Benchmark of chair fitting: batched over chairs and candidates vs one candidate at a time.

Also provides `synthetic_seated_points`, a simple seated body-proxy point cloud (buttocks patch,
thigh lines, lower legs, back columns) used by this benchmark and by the tests, and
`take_seated_points`, the body proxy of a synthesized take as the build fits it.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from functools import partial
from multiprocessing import get_context

import numpy as np
import torch

from motion.features import retarget_to_target_skeleton
from motion.geometry import yaw_matrix
from motion.proxy import BodyProxy
from motion.seeding import item_rng
from motion.synth import synthesize_sitting_take
from sampaug.chairs import KINDS, build_chair, sample_chair_spec
from sampaug.fitting import FitConfig, fit_chairs, fit_chairs_unbatched
from sampaug.sdf import ChairSDF, compute_chair_sdf
from sampaug.segment import detect_phases, seated_events


@dataclass(frozen=True)
class SeatedPoints:
    """A seated point cloud: (F, P, 3) points, (P,) region masks and (F, 3) pelvis positions."""

    points: np.ndarray
    masks: dict[str, np.ndarray]
    pelvis: np.ndarray


def _body_frame_points(seat_height: float, lean_deg: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Points of one seated pose facing +Z with the buttocks' bottom at (0, seat_height, 0)."""
    y = seat_height
    regions: dict[str, np.ndarray] = {}
    bx, bz = np.meshgrid(np.linspace(-0.14, 0.14, 7), np.linspace(-0.12, 0.02, 4), indexing="ij")
    regions["buttocks"] = np.stack([bx.ravel(), np.full(bx.size, y), bz.ravel()], axis=1)
    tx, tz = np.meshgrid([-0.1, 0.1], np.linspace(0.05, 0.30, 6), indexing="ij")
    regions["thighs"] = np.stack([tx.ravel(), np.full(tx.size, y), tz.ravel()], axis=1)
    drop = np.linspace(0.0, 1.0, 8)
    regions["legs"] = np.concatenate([
        np.stack([np.full(8, x), y + 0.06 - drop * (y - 0.02), 0.45 + 0.05 * drop], axis=1)
        for x in (-0.1, 0.1)
    ])
    rise = np.linspace(0.08, 0.55, 6)
    lean = np.tan(np.radians(lean_deg))
    regions["back"] = np.concatenate([
        np.stack([np.full(6, x), y + rise, -0.14 - rise * lean], axis=1) for x in (-0.1, 0.0, 0.1)
    ])
    points = np.concatenate(list(regions.values()))
    masks, start = {}, 0
    for name, region in regions.items():
        masks[name] = np.zeros(len(points), dtype=bool)
        masks[name][start:start + len(region)] = True
        start += len(region)
    return points, masks


def synthetic_seated_points(num_frames: int, seat_height: float, yaw: float = 0.0,
                            position: tuple[float, float] = (0.0, 0.0), lean_deg: float = 0.0,
                            jitter: float = 0.003, seed: int = 0) -> SeatedPoints:
    """A person sitting still (with `jitter` metres of noise per frame), facing (sin yaw, 0, cos yaw).

    The buttocks' bottom is at `seat_height` above `position` (x, z).
    """
    points, masks = _body_frame_points(seat_height, lean_deg)
    pelvis = np.array([0.0, seat_height + 0.1, -0.04])
    rng = item_rng(seed, f"seated-points-{num_frames}-{seat_height}-{lean_deg}")
    frames = points[None] + rng.normal(0.0, jitter, size=(num_frames, *points.shape))
    rotation = yaw_matrix(yaw)
    offset = np.array([position[0], 0.0, position[1]])
    return SeatedPoints(frames @ rotation.T + offset, masks, np.tile(rotation @ pelvis + offset, (num_frames, 1)))


def take_seated_points(take_id: str = "sit000", seed: int = 0) -> SeatedPoints:
    """The body proxy at the first seated event of a synthesized take, as the build fits it
    (retargeted joints, detected phases, contact regions)."""
    joints = retarget_to_target_skeleton(synthesize_sitting_take(take_id, seed).joints)
    event = seated_events(detect_phases(joints))[0]
    proxy = BodyProxy.default()
    seated = joints[event.start:event.end]
    return SeatedPoints(proxy.pose(seated), {name: proxy.region_mask(name) for name in ("buttocks", "thighs", "back")},
                        seated[:, 0])


BENCH_CONFIG = replace(FitConfig(), iterations=40)


def bench_chairs(num_chairs: int, seed: int = 0) -> list[ChairSDF]:
    """SDF grids of `num_chairs` procedural chairs cycling through the kinds."""
    kinds = list(KINDS.values())
    sdfs = []
    for i in range(num_chairs):
        mesh, _ = build_chair(sample_chair_spec(item_rng(seed, f"bench-chair-{i}"), kinds[i % len(kinds)]))
        sdfs.append(compute_chair_sdf(mesh, f"bench-chair-{i}"))
    return sdfs


def bench_fitting(num_chairs: int = 4, num_frames: int = 12, seed: int = 0,
                  config: FitConfig | None = None, threads: int = 1,
                  seated: SeatedPoints | None = None) -> dict:
    """Time `fit_chairs` (batched) against `fit_chairs_unbatched` on procedural chairs.

    Runs with `threads` torch threads (restored afterwards): on a shared machine, more threads
    than free cores make timings erratic. `seated` defaults to `synthetic_seated_points`.

    Returns:
        chairs, frames, points, fits/s of both, the speedup, the largest parameter difference
        between the two, and how many fits each accepted.
    """
    config = config or BENCH_CONFIG
    sdfs = bench_chairs(num_chairs, seed)
    if seated is None:
        seated = synthetic_seated_points(num_frames, seat_height=0.46, yaw=0.3, position=(0.2, -0.1), seed=seed)
    timings, results = {}, {}
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        for name, fit in (("batched", fit_chairs), ("unbatched", fit_chairs_unbatched)):
            # Warm-up: the first call in a process pays one-off allocation and dispatch costs.
            fit(seated.points, seated.masks, sdfs, replace(config, iterations=2), seed)
            start = time.perf_counter()
            results[name] = fit(seated.points, seated.masks, sdfs, config, seed)
            timings[name] = time.perf_counter() - start
    finally:
        torch.set_num_threads(previous_threads)
    difference = max(
        float(np.abs(np.subtract(a.object_to_world, b.object_to_world)).max())
        for a, b in zip(results["batched"], results["unbatched"])
    )
    return {
        "chairs": num_chairs,
        "threads": threads,
        "frames": int(seated.points.shape[0]),
        "points": int(seated.points.shape[1]),
        "candidates_per_chair": config.top_k,
        "iterations": config.iterations,
        "fits_per_s_batched": num_chairs / timings["batched"],
        "fits_per_s_unbatched": num_chairs / timings["unbatched"],
        "speedup": timings["unbatched"] / timings["batched"],
        "max_transform_difference": difference,
        "accepted_batched": sum(r.accepted for r in results["batched"]),
        "accepted_unbatched": sum(r.accepted for r in results["unbatched"]),
    }


def _batched_fit_seconds(seed: int, num_chairs: int) -> float:
    """Seconds of one batched fit of `num_chairs` procedural chairs to a take's seated frames, one thread."""
    torch.set_num_threads(1)
    chairs, seated = bench_chairs(num_chairs, seed), take_seated_points()
    start = time.perf_counter()
    fit_chairs(seated.points, seated.masks, chairs, BENCH_CONFIG, seed)
    return time.perf_counter() - start


def bench_take_fitting(num_chairs: int = 8) -> dict:
    """Chair fits/s on the seated frames of a synthesized take (the build's inputs): batched over
    chairs and candidates against the one-candidate loop (one thread each), and the batched fit
    in two single-threaded processes at once, as a 2-worker build runs it."""
    result = bench_fitting(num_chairs=num_chairs, seated=take_seated_points(), threads=1)
    fit_seconds = partial(_batched_fit_seconds, num_chairs=num_chairs)
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        list(pool.map(fit_seconds, [0, 1]))  # start-up, imports, warm-up
        seconds = list(pool.map(fit_seconds, [0, 1]))
    # Both run at once: 2 x num_chairs fits in the time of the slower one.
    return {**result, "fits_per_s_batched_2_processes": 2 * num_chairs / max(seconds)}
