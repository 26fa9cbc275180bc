"""The committed fingerprints of the tests' builds (`tests/fixtures/test_builds.fingerprint.json`).

They hold on any machine within `contract.compare.Tolerances`. After a change that is meant to
change what the builds write, regenerate them and say why in the commit:
`TESMO_WRITE_FINGERPRINTS=1 .venv/bin/python -m pytest tests/loco3dfront/test_build.py
tests/sampaug/test_build.py -k fingerprint`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from contract.fingerprint import compare_fingerprints, fingerprint

FIXTURE = Path(__file__).parent.parent / "fixtures" / "test_builds.fingerprint.json"


def check_fingerprint(built: Path, name: str) -> list[str]:
    """Why the build at `built` is not the fixture's `name` build (empty: it is); with
    TESMO_WRITE_FINGERPRINTS set, write its fingerprint into the fixture instead."""
    current = fingerprint(built)
    if os.environ.get("TESMO_WRITE_FINGERPRINTS"):
        stored = json.loads(FIXTURE.read_text()) if FIXTURE.is_file() else {}
        FIXTURE.write_text(json.dumps({**stored, name: current}, indent=1, sort_keys=True) + "\n")
        return []
    return compare_fingerprints(json.loads(FIXTURE.read_text())[name], current)
