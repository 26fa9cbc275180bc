import argparse
from dataclasses import dataclass

from pipelines.cli.main import build_parser
from pipelines.cli.options import add_options


def test_every_command_formats_its_help():
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, command in commands.choices.items():
        assert command.format_help(), name


@dataclass
class _Share:
    """A config with a percent sign in its docs.

    Args:
        weight: 2% of the loss at 1.
    """

    weight: float = 1.0


def test_a_percent_sign_in_a_docstring_reaches_the_help():
    for overrides in (False, True):
        parser = argparse.ArgumentParser()
        add_options(parser, _Share, overrides=overrides, defaults=_Share())
        assert "2% of the loss" in parser.format_help()
