"""The `generate` command (registered by `pipelines.cli`); see `pipelines.generate`."""

from __future__ import annotations

import argparse
import json

from pipelines.options import add_options, values_from

REQUIRED = ("runs", "front", "future", "room", "nav_text", "interact_text", "out")


def _generate(args: argparse.Namespace) -> int:
    from pipelines.generate import GenerateConfig, generate  # noqa: PLC0415

    report = generate(GenerateConfig(**values_from(args, GenerateConfig)))
    print(json.dumps({"out": str(args.out), "seconds": report["seconds"], "metrics": report["metrics"]}, indent=2))
    return 0


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Register `generate` on `python -m pipelines`."""
    from pipelines import generate  # noqa: PLC0415

    parser = commands.add_parser("generate", help="a room, a seat and two texts -> a motion that walks there and sits",
                                 description=generate.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_options(parser, generate.GenerateConfig, required=REQUIRED)
    parser.set_defaults(run=_generate)
