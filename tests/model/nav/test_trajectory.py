import numpy as np
import pytest
import torch

from model.core.text import HashingTextEncoder
from model.nav.floormap import RoomMap, crop_floor_map
from model.nav.paths import resample_path
from model.nav.trajectory import NavGuidance, NavRequest, path_blend, sample_navigation
from model.stages.trained import model_from_checkpoint
from tests.helpers.tiny_runs import train_tiny_runs


@pytest.fixture(scope="module")
def runs(body_root, tmp_path_factory):
    return train_tiny_runs(body_root, tmp_path_factory.mktemp("runs"))


def _request(trained, path=None, blend=1.0, frames=40):
    room = RoomMap(torch.ones(80, 80, dtype=torch.uint8), 0.1, -4.0, -4.0)
    crop = crop_floor_map(room, np.eye(4), trained.config.floor_crop)
    return NavRequest("r0", "a person walks forward", np.array([0, 0.9, 0, 1, 0], np.float32),
                      np.array([1.0, 0.9, 2.5, 0.0, 1.0], np.float32), frames, crop, path, blend)


def test_blend_zero_follows_the_path_and_blend_one_is_the_plain_sample(runs):
    trained = model_from_checkpoint(runs / "nav-scene" / "last.pt")
    text = HashingTextEncoder(384)
    path = resample_path(np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 2.5]]), 40)
    off = NavGuidance(0.0, 0.0)
    followed, _ = sample_navigation(trained, _request(trained, path, 0.0), text, off, sample_steps=4)
    assert np.abs(followed[:, [0, 2]] - path).max() <= 0.05
    plain, _ = sample_navigation(trained, _request(trained), text, off, sample_steps=4)
    unblended, _ = sample_navigation(trained, _request(trained, path, 1.0), text, off, sample_steps=4)
    np.testing.assert_array_equal(plain, unblended)
    mean, std = trained.mean, trained.std
    x0 = torch.randn(1, 196, 5)
    assert torch.equal(path_blend(torch.from_numpy(path)[None].float(), 1.0, mean, std)(x0, torch.tensor([3])), x0)


def test_guided_navigation_imposes_start_and_goal(runs):
    trained = model_from_checkpoint(runs / "nav-scene" / "last.pt")
    request = _request(trained)
    root, predicted = sample_navigation(trained, request, HashingTextEncoder(384), NavGuidance(), sample_steps=4)
    assert root.shape == (40, 5) and np.isfinite(root).all()
    np.testing.assert_allclose(root[0], request.start, atol=1e-5)
    np.testing.assert_allclose(root[-1], request.goal, atol=1e-5)
    assert not np.array_equal(predicted[1:-1], sample_navigation(
        trained, request, HashingTextEncoder(384), NavGuidance(0.0, 0.0), sample_steps=4)[1][1:-1])
