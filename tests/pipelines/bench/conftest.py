"""The model tests' fixtures (tiny synthetic shards, one torch thread) for the model benchmark."""

from tests.model.conftest import _one_thread, make_config, nav_data  # noqa: F401
