"""Command line: `python -m sampaug {build, inspect} ...`."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from loco3dfront.meshes import MeshLoadError
from pipelines.executor import ExecutorConfig


def _build(args: argparse.Namespace) -> int:
    # The executor lives in `pipelines` (which imports this package); the CLI is only a front door.
    from pipelines.sampaug_build import build_from_args  # noqa: PLC0415

    return build_from_args(args)


def _inspect(args: argparse.Namespace) -> int:
    from sampaug.inspect import inspect_sample  # noqa: PLC0415

    try:
        path = inspect_sample(args.data, args.sample_id, args.out)
    except (FileNotFoundError, KeyError, MeshLoadError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(json.dumps({"sample_id": args.sample_id, "png": str(path)}))
    return 0


def add_build_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of `build`."""
    parser.add_argument("--samp", type=Path, required=True, help="folder of SAMP takes (*.bvh, *_stageII.pkl)")
    parser.add_argument("--future", type=Path, required=True, help="3D-FUTURE-model folder (chairs)")
    parser.add_argument("--out", type=Path, required=True, help="dataset directory (e.g. data/sampaug)")
    parser.add_argument("--smplx-model", type=Path, default=None, help="SMPL-X model folder (for *_stageII.pkl)")
    parser.add_argument("--labels", type=Path, default=None, help="folder of <take_id>.json phase labels")
    parser.add_argument("--annotations", type=Path, default=None, help="captions file (segment id -> captions)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-takes", type=int, default=None, help="first N takes only")
    parser.add_argument("--chairs-per-group", type=int, default=8, help="chairs fitted per batch")
    ExecutorConfig.add_arguments(parser)


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser with one subparser per command."""
    parser = argparse.ArgumentParser(prog="python -m sampaug", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    build = commands.add_parser("build", help="build the SAMP augmentation shards")
    add_build_arguments(build)
    build.set_defaults(run=_build)
    inspect = commands.add_parser("inspect", help="draw a built sample's chair and seated body to a PNG")
    inspect.add_argument("data", type=Path, help="data root or the sampaug dataset directory")
    inspect.add_argument("sample_id")
    inspect.add_argument("--out", type=Path, required=True, help="PNG path")
    inspect.set_defaults(run=_inspect)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns the exit status."""
    args = build_parser().parse_args(argv)
    return args.run(args)
