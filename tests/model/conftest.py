"""Fixtures for the model tests: tiny synthetic shards written with pyarrow."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from model.core.config import RunConfig, preset
from model.core.text import CachedTextEncoder, HashingTextEncoder
from model.synthetic import SyntheticConfig, write_synthetic_dataset


@pytest.fixture(autouse=True)
def _one_thread():
    # Other processes share the two cores; OpenMP spinning with 2 threads makes steps 10x slower.
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture(scope="session")
def nav_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A contract-conforming dataset: 24/6/6 pairs in 2 shards per split, 3 rooms."""
    return write_synthetic_dataset(tmp_path_factory.mktemp("data") / "loco3dfront", SyntheticConfig())


@pytest.fixture
def hash_text() -> CachedTextEncoder:
    return CachedTextEncoder(HashingTextEncoder(384))


def _tiny_config(stage: str = "nav-base", branch: str = "controlnet") -> RunConfig:
    """A model small enough that a few steps take well under a second."""
    cfg = preset("small", stage)
    cfg.stage, cfg.scene.branch = stage, branch
    cfg.denoiser.latent_dim, cfg.denoiser.num_layers, cfg.denoiser.ff_dim = 32, 2, 64
    cfg.floor_crop.size, cfg.floor_crop.resolution = 64, 0.2
    cfg.scene.map_channels, cfg.scene.map_encoder_width = 8, 8
    cfg.diffusion.num_steps, cfg.diffusion.sample_steps = 100, 5
    cfg.train.batch_size, cfg.train.log_every, cfg.train.save_every = 4, 1, 3
    cfg.text_encoder = "hash"
    return cfg


@pytest.fixture
def make_config():
    """Factory `make_config(stage, branch) -> RunConfig` of a tiny model."""
    return _tiny_config


@pytest.fixture(scope="session")
def body_root(nav_data: Path) -> Path:
    """A data root with both datasets: the synthetic pairs and a synthetic SAMP augmentation."""
    from model.synthetic import write_synthetic_interactions

    write_synthetic_interactions(nav_data.parent / "sampaug", SyntheticConfig(pairs_per_split=(8, 2, 2)))
    return nav_data.parent
