"""Benchmark of the motion foundation: locomotion synthesis, HumanML3D feature extraction, and the
SAMP augmentation's per-take phase detection, segment cutting and captioning."""

from __future__ import annotations

import time

import numpy as np

from motion.features import joints_to_features
from motion.synth import synthesize_locomotion, synthesize_sitting_take
from sampaug.captions import detect_style, segment_captions
from sampaug.segment import SegmentConfig, cut_segments, detect_phases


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
        **bench_take_captions(),
    }


def bench_take_captions(takes: int = 4, seed: int = 0) -> dict:
    """Seconds per sitting take (about 50 s of motion) of phase detection + segment cutting, and
    of that + captioning every segment."""
    joints = [synthesize_sitting_take(f"sit{i:03d}", seed).joints for i in range(takes)]
    cut = captioned = 0.0
    for i, take in enumerate(joints):
        start = time.perf_counter()
        phases = detect_phases(take)
        segments = cut_segments(f"sit{i:03d}", phases, SegmentConfig(), seed)
        cut += time.perf_counter() - start
        for segment in segments:
            segment_captions(segment, detect_style(take, segment, phases), seed)
        captioned += time.perf_counter() - start
    return {"take_cut_seconds": cut / takes, "take_cut_and_caption_seconds": captioned / takes}
