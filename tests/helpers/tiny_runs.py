"""A RUNS folder as `make train` writes it (nav-base, nav-scene, body-base, body-object), of
tiny models trained for a step or two on the synthetic datasets, for tests of commands that
read trained runs."""

from __future__ import annotations

from pathlib import Path


def train_tiny_runs(data_root: Path, runs: Path, **denoiser) -> Path:
    """Train the four stages into `runs` on `data_root` (loco3dfront/ and sampaug/), with the
    `model.core.config.DenoiserConfig` overrides `denoiser`; returns `runs`."""
    from model.core.config import with_stage
    from model.stages.train import train
    from tests.model.conftest import _tiny_config

    for stage in ("nav-base", "nav-scene", "body-base", "body-object"):
        cfg = with_stage(_tiny_config(stage), stage)
        cfg.object.basis_points, cfg.object.hidden_dim, cfg.train.steps = 16, 16, 2
        for name, value in denoiser.items():
            setattr(cfg.denoiser, name, value)
        train(cfg, data_root, runs / stage)
    return runs


def unloadable_runs(root: Path) -> Path:
    """A RUNS folder under `root` whose checkpoints are not checkpoints: a command that loads a
    model from it fails, so a test sees whether a check came first."""
    for stage in ("nav-scene", "body-base", "body-object"):
        (root / "runs" / stage).mkdir(parents=True)
        (root / "runs" / stage / "last.pt").write_bytes(b"not a checkpoint")
    return root / "runs"
