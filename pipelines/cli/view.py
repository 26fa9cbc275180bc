"""`view`: motions in their room as one self-contained HTML page (registered by `pipelines.cli.main`)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from contract.atomic import atomic_write_json
from pipelines.checks import UsageError, input_dir, input_file, output_file

SOURCE_HELP = ("a `generate` output folder or a samples .parquet (sample, lift, interact); several are shown "
               "side by side with one clock")


def _panels(args: argparse.Namespace) -> list:
    """The panels of the page, in the order of the command line (ground truth first)."""
    from pipelines.viewer.scene import (  # noqa: PLC0415
        MOTION_FILE,
        dataset_panel,
        generate_panel,
        samples_panel,
        samples_row,
    )

    panels, sample_id = [], args.sample_id
    for source in args.sources:
        if source.suffix == ".parquet":
            input_file("SOURCE", source, "samples Parquet")
            schema, row = samples_row(source, args.row if sample_id is None else None, sample_id)
            sample_id = sample_id or row["sample_id"]
            panels.append(samples_panel(source, schema, row, args.data))
        else:
            input_dir("SOURCE", source, contains=(MOTION_FILE,), what="generate output")
            panels.append(generate_panel(source))
    if args.ground_truth or not args.sources:
        if args.data is None or sample_id is None:
            raise UsageError("--ground-truth: needs --data DATA and a sample (--sample-id, or a samples row)")
        panels.insert(0, dataset_panel(args.data, sample_id, "ground truth" if args.sources else sample_id))
    return panels


def _view(args: argparse.Namespace) -> int:
    from pipelines.cli.data import drawing_errors  # noqa: PLC0415
    from pipelines.viewer.page import blinded, write_page  # noqa: PLC0415
    from pipelines.viewer.scene import ViewerInputError  # noqa: PLC0415

    output_file("--out", args.out, (".html",))
    if args.blind is not None:
        output_file("--blind", args.blind, (".json",))
    if args.data is not None:
        input_dir("--data", args.data, what="data root")
    if args.row is not None and args.sample_id is not None:
        raise UsageError("--row and --sample-id: give one (both pick the samples row)")
    if not args.sources and (args.data is None or args.sample_id is None):
        raise UsageError("give SOURCE (a generate folder or a samples .parquet) or --data DATA --sample-id ID")
    start = time.perf_counter()
    with drawing_errors():
        try:
            panels = _panels(args)
        except ViewerInputError as error:
            raise UsageError(str(error)) from None
    if args.blind is not None:
        panels, key = blinded(panels, args.seed, panels[0].sample_id or args.out.stem)
        atomic_write_json(args.blind, {"page": str(args.out), "seed": args.seed, "panels": key})
    title = args.title or " | ".join(p.title for p in panels)
    write_page(panels, args.out, title)
    print(json.dumps({"out": str(args.out), "bytes": args.out.stat().st_size, "panels": [p.title for p in panels],
                      "seconds": round(time.perf_counter() - start, 2)}, indent=1))
    return 0


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Register `view` on `python -m pipelines`."""
    view = commands.add_parser("view", help="motions in their room as one self-contained HTML page (three.js)")
    view.add_argument("sources", type=Path, nargs="*", metavar="SOURCE", help=SOURCE_HELP)
    view.add_argument("--data", type=Path, default=None,
                      help="data root: the rooms and chairs of the rows, and --sample-id's dataset row")
    view.add_argument("--sample-id", default=None, help="a Loco-3D-FRONT pair or SAMP augmentation sample "
                      "(with --data and no SOURCE), or the row of each samples Parquet")
    view.add_argument("--row", type=int, default=None, help="row of the first samples Parquet (default 0); its "
                      "sample_id picks the rows of the others")
    view.add_argument("--ground-truth", action="store_true", help="show the dataset row (from --data) first")
    view.add_argument("--title", default=None, help="page title (default: the panels' titles)")
    view.add_argument("--blind", type=Path, default=None, metavar="KEY.json", help="perceptual study: shuffle "
                      "the panels, title them A, B, ... and write which is which to KEY.json")
    view.add_argument("--seed", type=int, default=0, help="seed of the --blind order (with the sample id)")
    view.add_argument("--out", type=Path, required=True, help="the HTML file")
    view.set_defaults(run=_view)
