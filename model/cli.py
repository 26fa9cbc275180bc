"""`python -m model train|sample|evaluate|bench` (also the `tesmo-model` console script)."""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

from model.config import RunConfig, preset


def _train_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train a navigation stage")
    p.add_argument("--stage", choices=["nav-base", "nav-scene"], required=True)
    p.add_argument("--data", type=Path, required=True, help="dataset folder with manifest.json")
    p.add_argument("--out", type=Path, required=True, help="run folder")
    p.add_argument("--config", choices=["small", "paper"], default="paper")
    p.add_argument("--steps", type=int, help="total optimisation steps")
    p.add_argument("--batch-size", type=int)
    p.add_argument("--lr", type=float)
    p.add_argument("--seed", type=int)
    p.add_argument("--num-workers", type=int)
    p.add_argument("--log-every", type=int)
    p.add_argument("--save-every", type=int)
    p.add_argument("--known-weight", type=float, help="loss weight of the imposed start/goal values")
    p.add_argument("--velocity-weight", type=float, help="weight of the velocity loss (default: the preset's)")
    p.add_argument("--collision-weight", type=float,
                   help="weight of the floor-map collision term in scene stages (default: the preset's)")
    p.add_argument("--known-relative", action=argparse.BooleanOptionalAction,
                   help="frames encoded relative to the start and goal (default: the preset's)")
    p.add_argument("--resume", action="store_true", help="continue from RUN/last.pt")
    p.add_argument("--base", type=Path, help="nav-base checkpoint (default RUN/../nav-base/last.pt)")
    p.add_argument("--scene-branch", choices=["none", "controlnet", "single"], default="controlnet")
    p.add_argument("--one-stage", action="store_true", help="train branch and base together from scratch")
    p.add_argument("--text-encoder", help="minilm[:dir] | clip:dir | hash[:dim]")


def _sample_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sample", help="generate root trajectories for a split")
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--data", type=Path, required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--limit", type=int)
    p.add_argument("--steps", type=int, help="respaced denoising steps")
    p.add_argument("--guidance-scale", type=float)
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True, help="output .parquet")


def _evaluate_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("evaluate", help="goal errors and collision ratio of samples (or of the ground truth)")
    p.add_argument("--data", type=Path, required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--samples", type=Path, help="samples .parquet of `sample` (default: score the ground truth)")
    p.add_argument("--per-pair", type=Path, help="also write the per-pair metrics to this CSV")


def _bench_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="CPU throughput numbers as JSON")
    p.add_argument("--data", type=Path, help="dataset folder (default: a synthetic one)")
    p.add_argument("--config", choices=["small", "paper"], default="small")


def run_config_from_args(args: argparse.Namespace) -> RunConfig:
    """The preset named by --config with the command line's overrides (--steps is applied by the
    trainer, so that it also extends a resumed run)."""
    cfg = preset(args.config)
    cfg.stage = args.stage
    cfg.scene.branch = args.scene_branch if args.stage == "nav-scene" else "none"
    cfg.scene.one_stage = args.one_stage
    if args.text_encoder:
        cfg.text_encoder = args.text_encoder
    if args.known_relative is not None:
        cfg.denoiser.known_relative = args.known_relative
    for name in ("batch_size", "lr", "seed", "num_workers", "log_every", "save_every", "known_weight",
                 "velocity_weight", "collision_weight"):
        value = getattr(args, name)
        if value is not None:
            setattr(cfg.train, name, value)
    return cfg


def main(argv: list[str] | None = None) -> None:
    """Entry point."""
    parser = argparse.ArgumentParser(prog="python -m model", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    _train_parser(sub)
    _sample_parser(sub)
    _evaluate_parser(sub)
    _bench_parser(sub)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if args.command == "train":
        from model.train import train

        print(train(run_config_from_args(args), args.data, args.out, resume=args.resume, base=args.base,
                    steps=args.steps))
    elif args.command == "sample":
        from model.sample import SampleConfig, sample_to_parquet

        cfg = SampleConfig(args.split, args.limit, args.steps, args.guidance_scale, args.batch_size, args.seed)
        print(sample_to_parquet(args.checkpoint, args.data, args.out, cfg))
    elif args.command == "evaluate":
        from model.evaluate import SplitEvaluator, summarise

        evaluator = SplitEvaluator(args.data, args.split)
        per_pair = evaluator.score(*evaluator.read_samples(args.samples)) if args.samples else \
            evaluator.score(evaluator.ground_truth())
        if args.per_pair:
            per_pair.to_csv(args.per_pair, index=False)
        print(json.dumps(summarise(per_pair), indent=2))
    else:
        from model.bench import run_all

        print(json.dumps(run_all(args.data, args.config), indent=2))
