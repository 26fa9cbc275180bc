"""The lock (constraints.txt) agrees with pyproject.toml and is what this environment runs.

`make setup` installs the lock; `make lock` rewrites it (scripts/lock.sh). The same bytes for the
same seed hold only for the same lock, so a dependency added, removed or re-ranged without a new
lock fails here, and so does a venv that drifted from it (rerun `make setup`).
"""

from __future__ import annotations

import tomllib
from importlib import metadata
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent
PROJECT = "tesmo-toolkit"


def _lock() -> dict[str, str]:
    pins: dict[str, str] = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        name, sep, version = line.partition("==")
        assert sep and version, f"constraints.txt: {line!r} is not pinned with =="
        key = canonicalize_name(name)
        assert key not in pins, f"constraints.txt pins {name} twice"
        pins[key] = version.strip()
    return pins


def _declared() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    texts = [*project["project"]["dependencies"], *project["project"]["optional-dependencies"]["dev"],
             *project["build-system"]["requires"]]
    return [Requirement(text) for text in texts]


def test_every_declared_requirement_is_locked_at_a_version_it_accepts():
    pins = _lock()
    for requirement in _declared():
        pin = pins.get(canonicalize_name(requirement.name))
        assert pin is not None, f"{requirement} is not in constraints.txt: run `make lock`"
        assert requirement.specifier.contains(pin, prereleases=True), \
            f"constraints.txt pins {requirement.name}=={pin}, pyproject.toml asks {requirement}: run `make lock`"


def _closure() -> dict[str, metadata.Distribution]:
    """The installed distributions the project needs (its dev extra and their extras included)."""
    found: dict[str, metadata.Distribution] = {}
    todo = [(Requirement(f"{PROJECT}[dev]"), None)]
    while todo:
        requirement, _ = todo.pop()
        key = canonicalize_name(requirement.name)
        if key in found:
            continue
        found[key] = metadata.distribution(requirement.name)
        extras = requirement.extras or {""}
        for text in found[key].requires or []:
            child = Requirement(text)
            if child.marker is None or any(child.marker.evaluate({"extra": extra}) for extra in extras):
                todo.append((child, key))
    del found[canonicalize_name(PROJECT)]
    return found


def test_the_environment_is_the_lock_and_the_lock_covers_what_the_project_needs():
    pins = _lock()
    needed = _closure()
    unlocked = sorted(name for name in needed if name not in pins)
    assert not unlocked, f"installed for the project but not in constraints.txt: {unlocked}; run `make lock`"
    drifted = {name: (dist.version, pins[name]) for name, dist in needed.items() if dist.version != pins[name]}
    assert not drifted, f"installed (version, locked version) differ: {drifted}; run `make setup`"
