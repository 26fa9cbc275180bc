"""Fixtures of the pipelines tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers.view_data import write_view_data


@pytest.fixture(scope="session")
def view_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A data root with a built Loco-3D-FRONT pair (and its mirror) and SAMP samples with chairs."""
    return write_view_data(tmp_path_factory.mktemp("view") / "data")
