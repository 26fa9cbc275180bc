"""`python -m pipelines <command>` (also `tesmo`): the one command face of the toolkit.

Data: `datasets`, `build loco3dfront|sampaug`, `synth`, `rooms`, `show-room`, `inspect`,
`render`, `schema`. Models: `train`, `train-stage`, `sample`, `lift`, `interact`, `evaluate`,
`evaluate-body`, `evaluator`, `eval`, `bench`, `generate`. Viewing: `view`. A user error
(a missing or wrong input, an unwritable output, a checkpoint of the wrong stage, a build that
would be empty) is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import logging
import sys
import typing
from collections.abc import Sequence

from contract.errors import DatasetError
from pipelines.checks import UsageError

USER_ERRORS: tuple[type[BaseException], ...] = (UsageError, DatasetError)


def _user_errors() -> tuple[type[BaseException], ...]:
    """Errors that report bad inputs (found while working) rather than bugs."""
    from motion.errors import MotionInputError  # noqa: PLC0415
    from pipelines.build.executor import PlanChangedError  # noqa: PLC0415
    from pipelines.build.summary import EmptyBuildError  # noqa: PLC0415

    return (*USER_ERRORS, MotionInputError, PlanChangedError, EmptyBuildError)


class OneLineErrors(argparse.ArgumentParser):
    """argparse with its usage errors as one line (`error: <command>: <message>`), exit 2."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The parser with one subcommand per task."""
    from pipelines.cli import data as cli_data  # noqa: PLC0415
    from pipelines.cli import eval as cli_eval
    from pipelines.cli import generate as cli_generate
    from pipelines.cli import models as cli_model
    from pipelines.cli import view as cli_view

    parser = OneLineErrors(prog="python -m pipelines", description=__doc__,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    cli_data.add_commands(commands)
    cli_model.add_commands(commands)
    cli_view.add_commands(commands)
    cli_generate.add_commands(commands)
    cli_eval.add_commands(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.run(args)
    except _user_errors() as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
