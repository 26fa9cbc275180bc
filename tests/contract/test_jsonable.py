from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np
import pytest

from contract.jsonable import config_hash, to_jsonable


class Mode(Enum):
    FAST = "fast"


@dataclass(frozen=True)
class Inner:
    path: Path
    weights: tuple[float, ...]


@dataclass(frozen=True)
class Outer:
    inner: Inner
    mode: Mode
    count: np.int64


def test_config_to_json_and_hash():
    cfg = Outer(Inner(Path("/a/b"), (1.0, 2.5)), Mode.FAST, np.int64(3))
    assert to_jsonable(cfg) == {"inner": {"path": "/a/b", "weights": [1.0, 2.5]}, "mode": "fast", "count": 3}
    assert config_hash(cfg) == config_hash(Outer(Inner(Path("/a/b"), (1.0, 2.5)), Mode.FAST, np.int64(3)))
    assert config_hash(cfg) != config_hash(Outer(Inner(Path("/a/b"), (1.0, 2.6)), Mode.FAST, np.int64(3)))
    with pytest.raises(TypeError, match="object"):
        to_jsonable(object())
