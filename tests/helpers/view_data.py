"""A tiny data root for the viewer: a one-house Loco-3D-FRONT build and a synthetic SAMP
augmentation with box chairs."""

from __future__ import annotations

from pathlib import Path

from loco3dfront.build import LocoBuildConfig
from loco3dfront.pairs import PairConfig
from model.synthetic import SyntheticConfig, write_synthetic_interactions
from pipelines.build.executor import ExecutorConfig
from pipelines.build.loco3dfront import build_loco3dfront
from tests.helpers import sources


def write_view_data(root: Path) -> Path:
    """`root/sources/`, `root/loco3dfront/` (a pair and its mirror) and `root/sampaug/`; returns root."""
    front, future = sources.write_houses(root / "sources", houses=1, seed=1)
    humanml3d = sources.write_locomotion(root / "sources", clips=2, seed=2)
    config = LocoBuildConfig(humanml3d=str(humanml3d), front=str(front), future=str(future),
                             out=str(root / "loco3dfront"), seed=3, pairs=PairConfig(rooms_per_clip=1))
    build_loco3dfront(config, ExecutorConfig(progress=False, workers=1))
    write_synthetic_interactions(root / "sampaug", SyntheticConfig(pairs_per_split=(2, 1, 1)))
    return root
