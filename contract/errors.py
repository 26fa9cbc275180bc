"""Errors of the data contract; every message names the file it is about."""

from __future__ import annotations


class DatasetError(ValueError):
    """A dataset, manifest or shard that does not follow the contract."""


class SchemaVersionError(DatasetError):
    """Data written with a contract version this reader does not accept."""
