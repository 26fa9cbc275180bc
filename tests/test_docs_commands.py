"""Every command the README and the docs pages show runs as written: each `python -m pipelines`
line parses with the real command line (options, choices, required arguments), and each
`make` target exists. The README stays an entry point of at most 200 lines."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from pipelines.cli.main import build_parser

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
FENCE = re.compile(r"```(?:bash|sh)\n(.*?)```", re.S)


def _commands(page: Path) -> list[str]:
    """The shell commands of a page's bash blocks (continuations joined, comments dropped)."""
    commands = []
    for block in FENCE.findall(page.read_text()):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #", 1)[0].strip()
            commands += [part.strip() for part in line.split("&&") if part.strip()]
    return commands


def _pipelines_argv(command: str) -> list[str] | None:
    words = shlex.split(command)
    if "-m" in words and words[words.index("-m") + 1] == "pipelines" and "python" in words[0]:
        return words[words.index("-m") + 2:]
    return None


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_pipelines_command_of_the_page_parses(page):
    parser = build_parser()
    for command in _commands(page):
        argv = _pipelines_argv(command)
        if argv is not None:
            try:
                parser.parse_args(argv)
            except SystemExit as error:
                pytest.fail(f"{page.name}: `{command}` does not parse (exit {error.code})")


def test_every_make_target_of_the_pages_exists():
    targets = set(re.findall(r"^([a-z][a-z-]*):", (REPO / "Makefile").read_text(), re.M))
    used = {shlex.split(c)[1] for page in PAGES for c in _commands(page) if c.startswith("make ")}
    assert used and used <= targets, used - targets


def test_the_readme_shows_commands_of_every_family_in_at_most_200_lines():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    shown = {argv[0] for c in _commands(REPO / "README.md") if (argv := _pipelines_argv(c))}
    assert {"build", "train-stage", "sample", "generate", "view", "eval", "compare"} <= shown
