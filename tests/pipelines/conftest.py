"""Fixtures of the pipelines tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from loco3dfront.front import read_house
from model.synthetic import SyntheticConfig, write_synthetic_dataset, write_synthetic_interactions
from pipelines.generation.scene import is_seating
from tests.helpers.sources import write_houses
from tests.helpers.tiny_runs import train_tiny_runs
from tests.helpers.view_data import write_view_data


@pytest.fixture(scope="session")
def view_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A data root with a built Loco-3D-FRONT pair (and its mirror) and SAMP samples with chairs."""
    return write_view_data(tmp_path_factory.mktemp("view") / "data")


@pytest.fixture(scope="session")
def house(tmp_path_factory):
    """(house JSON, 3D-FUTURE folder, a room of it with seating) of one procedural house."""
    front, future = write_houses(tmp_path_factory.mktemp("sources"), 1, seed=0)
    path = sorted(front.glob("*.json"))[0]
    room = next(r for r in read_house(path, future).rooms if any(is_seating(i) for i in r.furniture))
    return path, future, room


@pytest.fixture(scope="session")
def runs(tmp_path_factory):
    """A RUNS folder of tiny trained stages (tests.helpers.tiny_runs)."""
    data = tmp_path_factory.mktemp("data")
    write_synthetic_dataset(data / "loco3dfront", SyntheticConfig())
    write_synthetic_interactions(data / "sampaug", SyntheticConfig(pairs_per_split=(8, 2, 2)))
    return train_tiny_runs(data, tmp_path_factory.mktemp("runs"))
