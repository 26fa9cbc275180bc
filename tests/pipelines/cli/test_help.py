"""Every option of every command explains itself: its own sentence, and its default."""

from __future__ import annotations

import argparse
from collections.abc import Iterator

from pipelines.cli.main import build_parser


def _options(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> Iterator[tuple[tuple[str, ...], argparse.Action]]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _options(sub, (*path, name))
        elif not isinstance(action, argparse._HelpAction):
            yield path, action


def _name(path: tuple[str, ...], action: argparse.Action) -> str:
    return f"{' '.join(path)} {'/'.join(action.option_strings) or action.dest}"


def test_every_option_has_a_help_sentence_of_its_own():
    options = list(_options(build_parser()))
    assert len(options) > 200
    missing = [_name(p, a) for p, a in options if not (a.help or "").split("(default")[0].strip()]
    assert missing == []
    seen: dict[tuple, str] = {}
    repeated = []
    for path, action in options:
        key = (path, action.help)
        if key in seen:
            repeated.append(f"{_name(path, action)} repeats {seen[key]}")
        seen.setdefault(key, _name(path, action))
    assert repeated == []


def test_every_option_with_a_default_shows_it():
    silent = [_name(p, a) for p, a in _options(build_parser())
              if a.option_strings and not a.required and a.default not in (None, False, argparse.SUPPRESS)
              and "default" not in (a.help or "")]
    assert silent == []
