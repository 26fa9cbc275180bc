"""Command line: `python -m pipelines {datasets, bench} ...` (what the Makefile runs)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path


def _datasets(args: argparse.Namespace) -> int:
    from pipelines.datasets import build_datasets  # noqa: PLC0415

    print(json.dumps(build_datasets(args.data, args.scale, args.workers, args.backend, args.address), indent=1))
    return 0


def _bench(args: argparse.Namespace) -> int:
    from pipelines.bench import run_benchmarks  # noqa: PLC0415

    print(json.dumps(run_benchmarks(args.out, args.only), indent=1))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m pipelines", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    datasets = commands.add_parser("datasets", help="procedural sources + dataset builds")
    datasets.add_argument("--data", type=Path, default=Path("data"))
    datasets.add_argument("--scale", default="default", help="default, small or paper")
    datasets.add_argument("--workers", type=int, default=2)
    datasets.add_argument("--backend", choices=("local", "ray"), default="local")
    datasets.add_argument("--address", default=None)
    datasets.set_defaults(run=_datasets)
    bench = commands.add_parser("bench", help="benchmarks, JSON under --out")
    bench.add_argument("--out", type=Path, default=Path("bench"))
    bench.add_argument("--only", nargs="*", default=None, help="benchmark names to run")
    bench.set_defaults(run=_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.run(args)
