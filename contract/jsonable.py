"""Configs as plain JSON data: for `config.json` files, manifests and content hashes."""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np


def to_jsonable(value: Any) -> Any:
    """A config (dataclasses, mappings, sequences, paths, enums, numpy values) as plain JSON data."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, enum.Enum):
        return to_jsonable(value.value)
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"cannot store a {type(value).__name__} as JSON: {value!r}")


def canonical_json(value: Any) -> str:
    """Compact JSON with sorted keys: the same value gives the same string."""
    return json.dumps(to_jsonable(value), sort_keys=True, separators=(",", ":"))


def config_hash(config: Any) -> str:
    """sha256 of the canonical JSON of a config."""
    return hashlib.sha256(canonical_json(config).encode()).hexdigest()
