"""Benchmark of the motion foundation: locomotion synthesis and HumanML3D feature extraction."""

from __future__ import annotations

import time

import numpy as np

from motion.features import joints_to_features
from motion.synth import synthesize_locomotion


def bench_motion(clips: int = 100, seed: int = 0) -> dict:
    """Locomotion synthesis and HumanML3D feature extraction, clips/s on one process."""
    start = time.perf_counter()
    joints = [synthesize_locomotion(f"b{i:05d}", seed).joints for i in range(clips)]
    synth_seconds = time.perf_counter() - start
    long = [j for j in joints if len(j) >= 150] or joints
    start = time.perf_counter()
    for j in long:
        joints_to_features(j)
    feature_seconds = time.perf_counter() - start
    return {
        "synthesis_clips": clips, "synthesis_mean_frames": float(np.mean([len(j) for j in joints])),
        "synthesis_clips_per_s": clips / synth_seconds,
        "features_clips": len(long), "features_mean_frames": float(np.mean([len(j) for j in long])),
        "features_clips_per_s": len(long) / feature_seconds,
    }
