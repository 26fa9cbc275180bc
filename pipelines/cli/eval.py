"""`eval` (make eval): the paper's Tables 1, 2, 4 from the runs of `make train` and `make evaluator`
(registered by `pipelines.cli.main`)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from contract.tables import LOCO3DFRONT, SAMPAUG
from pipelines.checks import UsageError, input_checkpoint, input_dataset, output_dir, positive
from pipelines.cli.options import add_options, values_from

NEEDED = ("nav-base", "nav-scene", "body-base", "body-object")


def _eval(args: argparse.Namespace) -> int:
    from model.evaluator.metrics import RETRIEVAL_BATCH  # noqa: PLC0415
    from pipelines.cli.models import _split  # noqa: PLC0415
    from pipelines.evaluation.run import EvalConfig, run_eval  # noqa: PLC0415

    cfg = EvalConfig(**values_from(args, EvalConfig))
    dataset = input_dataset("--data", args.data, LOCO3DFRONT)
    _split(dataset, cfg.split)
    _split(input_dataset("--data", args.data, SAMPAUG), cfg.split, SAMPAUG)
    for stage in NEEDED:
        input_checkpoint("--runs", args.runs / stage / "last.pt", (stage,))
    input_checkpoint("--runs", args.runs / "evaluator" / "last.pt", kind="evaluator")
    output_dir("--reports", args.reports)
    for option, value in (("--seeds", cfg.seeds), ("--sample-steps", cfg.sample_steps), ("--repeats", cfg.repeats),
                          ("--workers", cfg.workers), ("--figure-pairs", cfg.figure_pairs)):
        positive(option, value)
    if cfg.limit is not None and cfg.limit < RETRIEVAL_BATCH:
        raise UsageError(f"--limit {cfg.limit}: R-precision needs at least {RETRIEVAL_BATCH} samples")
    command = shlex.join(["python", "-m", "pipelines", *sys.argv[1:]])
    result = run_eval(args.data, args.runs, args.reports, cfg, command)
    print(json.dumps({"tables": str(args.reports / "tables.md"), "sanity": result["sanity"],
                      "wall_seconds": result["wall_seconds"]}, indent=2))
    return 0


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Register `eval` on `python -m pipelines`."""
    from pipelines.evaluation.run import EvalConfig  # noqa: PLC0415

    parser = commands.add_parser("eval", help="the paper's Tables 1, 2, 4 into REPORTS (make eval)")
    parser.add_argument("--data", type=Path, default=Path("data"),
                        help="data root holding loco3dfront/ and sampaug/ (default: %(default)s)")
    parser.add_argument("--runs", type=Path, default=Path("runs"),
                        help="runs of make train and make evaluator (default: %(default)s)")
    parser.add_argument("--reports", type=Path, default=Path("reports"), help="output folder (default: %(default)s)")
    add_options(parser, EvalConfig)
    parser.set_defaults(run=_eval)
