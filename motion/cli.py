"""Command line: `python -m motion {synth, render} ...`."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from motion.errors import MotionInputError
from motion.synth.dataset import SynthConfig, write_synthetic_dataset


@dataclass(frozen=True)
class RenderConfig:
    """`python -m motion render` options."""

    input: Path
    out: Path
    strip: Path | None = None
    fps: int = 20


def load_joints(path: Path) -> np.ndarray:
    """(T, 22, 3) joints from a joints .npy, a HumanML3D features .npy (T, 263) or a .bvh."""
    from motion.features import features_to_joints
    from motion.formats.bvh import read_bvh

    path = Path(path)
    if path.suffix == ".bvh":
        return read_bvh(path, target_fps=20).joints
    if path.suffix != ".npy":
        raise MotionInputError(path, "expected a .npy (joints or features) or .bvh file",
                               kind="unknown_format")
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as error:
        raise MotionInputError(path, f"unreadable .npy: {error}", kind="corrupt_npy") from error
    if array.ndim == 2 and array.shape[1] == 263:
        return features_to_joints(array)
    if array.ndim == 3 and array.shape[1:] == (22, 3):
        return array
    raise MotionInputError(path, f"expected (T, 22, 3) joints or (T, 263) features, got "
                           f"{array.shape}", kind="bad_shape")


def run_synth(config: SynthConfig) -> int:
    """Write the synthetic dataset and print its summary as JSON."""
    started = time.perf_counter()
    summary = write_synthetic_dataset(config)
    report = asdict(summary) | {"out": str(config.out), "seconds": round(time.perf_counter() - started, 2)}
    print(json.dumps(report, indent=1))
    return 0


def run_render(config: RenderConfig) -> int:
    """Render a motion file as an animation (and optionally a strip PNG)."""
    from motion.render import save_animation, save_strip

    try:
        joints = load_joints(config.input)
        written = [str(save_animation(joints, config.out, fps=config.fps))]
        if config.strip is not None:
            written.append(str(save_strip(joints, config.strip)))
    except (MotionInputError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(json.dumps({"frames": int(len(joints)), "written": written}))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one subcommand per task."""
    parser = argparse.ArgumentParser(prog="python -m motion", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    synth = sub.add_parser("synth", help="write procedural HumanML3D clips and SAMP-style takes")
    synth.add_argument("--out", type=Path, required=True, help="output folder")
    synth.add_argument("--clips", type=int, default=SynthConfig.clips, help="locomotion clips")
    synth.add_argument("--takes", type=int, default=SynthConfig.takes, help="sitting takes")
    synth.add_argument("--seed", type=int, default=SynthConfig.seed)
    synth.add_argument("--workers", type=int, default=SynthConfig.workers)
    render = sub.add_parser("render", help="stick-figure animation of a .npy or .bvh motion")
    render.add_argument("input", type=Path, help="joints .npy (T, 22, 3), features .npy or .bvh")
    render.add_argument("--out", type=Path, required=True, help="animation (.gif, or .mp4 with ffmpeg)")
    render.add_argument("--strip", type=Path, default=None, help="also write a strip of frames (PNG)")
    render.add_argument("--fps", type=int, default=RenderConfig.fps)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `python -m motion` and `tesmo-motion`."""
    args = build_parser().parse_args(argv)
    if args.command == "synth":
        if min(args.clips, args.takes) < 0 or args.workers < 1:
            print("error: --clips and --takes must be >= 0 and --workers >= 1", file=sys.stderr)
            return 2
        return run_synth(SynthConfig(args.out, args.clips, args.takes, args.seed, args.workers))
    return run_render(RenderConfig(args.input, args.out, args.strip, args.fps))
