"""The `generate` and `generate-batch` commands (registered by `pipelines.cli.main`); see
`pipelines.generation.run` and `pipelines.generation.batch`."""

from __future__ import annotations

import argparse
import json

from pipelines.cli.options import add_options, values_from

REQUIRED = ("runs", "front", "future", "room", "out")


def _generate(args: argparse.Namespace) -> int:
    from pipelines.generation.run import GenerateConfig, generate  # noqa: PLC0415

    report = generate(GenerateConfig(**values_from(args, GenerateConfig)))
    print(json.dumps({"out": str(args.out), "seconds": report["seconds"], "metrics": report["metrics"]}, indent=2))
    return 0


def _generate_batch(args: argparse.Namespace) -> int:
    from pipelines.generation.batch import BatchConfig, run_batch  # noqa: PLC0415
    from pipelines.generation.run import GenerateConfig  # noqa: PLC0415

    defaults = values_from(args, GenerateConfig, skip_none=True)
    defaults.pop("out")  # the batch's folder, not a row's
    lines = run_batch(BatchConfig(**values_from(args, BatchConfig)), defaults)
    counts = {s: sum(line["status"] == s for line in lines) for s in ("done", "failed", "skipped")}
    print(json.dumps({"out": str(args.out), **counts, "resumed": sum(bool(line.get("resumed")) for line in lines),
                      "failed_rows": {line["id"]: line["reason"] for line in lines if line["status"] == "failed"}},
                     indent=2))
    return 1 if counts["failed"] else 0


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Register `generate` on `python -m pipelines`."""
    from pipelines.generation import run as generate  # noqa: PLC0415

    parser = commands.add_parser("generate", help="a room, a seat and two texts -> a motion that walks there and sits",
                                 description=generate.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_options(parser, generate.GenerateConfig, required=REQUIRED)
    parser.set_defaults(run=_generate)

    from pipelines.generation import batch as generate_batch  # noqa: PLC0415

    parser = commands.add_parser("generate-batch", help="generate over the rows of a CSV/JSON, resumable, local or Ray",
                                 description=generate_batch.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_options(parser, generate_batch.BatchConfig)
    add_options(parser, generate.GenerateConfig, skip=("out",), overrides=True)
    parser.set_defaults(run=_generate_batch)
