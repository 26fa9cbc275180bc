"""Running `python -m pipelines` in-process and checking its one-line user errors."""

from __future__ import annotations

from pipelines.cli.main import main


def run(capsys, *argv) -> tuple[int, str, str]:
    """(status, stdout, stderr) of one command."""
    capsys.readouterr()
    status = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def assert_user_error(capsys, argv: list, *fragments: str) -> str:
    """The command exits 2 with one `error:` line on stderr holding every fragment."""
    status, _, err = run(capsys, *argv)
    lines = [line for line in err.splitlines() if not line.startswith("INFO ")]
    assert status == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]
