import numpy as np
import pytest
import torch

from model.core.text import HashingTextEncoder
from model.nav.floormap import RoomMap, crop_floor_map
from model.nav.paths import resample_path
from model.nav.trajectory import NavGuidance, NavRequest, at_own_pace, ease_in, path_blend, sample_navigation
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


def test_the_path_at_a_walks_own_pace_keeps_its_speeding_up_and_its_ends():
    path = torch.from_numpy(resample_path(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]), 21)).float()[None]
    # A walk along a straight line that starts slowly: a quarter of its length in its first half.
    fractions = torch.cat([torch.linspace(0.0, 0.25, 11), torch.linspace(0.25, 1.0, 11)[1:]])
    walk = torch.stack([3.0 * fractions, torch.full_like(fractions, 5.0)], dim=-1)[None]
    paced = at_own_pace(walk, path)
    torch.testing.assert_close(paced[0, 0], path[0, 0])
    torch.testing.assert_close(paced[0, -1], path[0, -1])
    torch.testing.assert_close(paced[0, 10], torch.tensor([1.0, 0.0]))  # a quarter of the 4 m path
    progress = torch.where(paced[0, :, 0] < 2.0 - 1e-6, paced[0, :, 0], 2.0 + paced[0, :, 1])  # metres along it
    assert torch.all(progress[1:] >= progress[:-1] - 1e-6)


def test_a_pace_blend_pulls_across_the_path_and_refuses_unknown_modes(runs):
    trained = model_from_checkpoint(runs / "nav-scene" / "last.pt")
    mean, std = trained.mean, trained.std
    path = torch.from_numpy(resample_path(np.array([[0.0, 0.0], [0.0, 3.0]]), 31)).float()[None]
    x0 = torch.zeros(1, 196, 5)
    x0[0, :31, 0] = 0.4  # walking beside the path, at its pace
    x0[0, :31, 2] = torch.linspace(0.0, 3.0, 31)
    normalised = (x0 - mean) / std
    blended = path_blend(path, 0.25, mean, std, "pace")(normalised, torch.tensor([3])) * std + mean
    torch.testing.assert_close(blended[0, :31, 0], torch.full((31,), 0.1), atol=1e-5, rtol=0)
    torch.testing.assert_close(blended[0, :31, 2], x0[0, :31, 2], atol=1e-5, rtol=0)
    with pytest.raises(ValueError, match="blend_to"):
        path_blend(path, 0.5, mean, std, "nearest")


def test_guided_navigation_imposes_start_and_goal(runs):
    trained = model_from_checkpoint(runs / "nav-scene" / "last.pt")
    request = _request(trained)
    root, predicted = sample_navigation(trained, request, HashingTextEncoder(384), NavGuidance(), sample_steps=4)
    assert root.shape == (40, 5) and np.isfinite(root).all()
    np.testing.assert_allclose(root[0], request.start, atol=1e-5)
    np.testing.assert_allclose(root[-1], request.goal, atol=1e-5)
    assert not np.array_equal(predicted[1:-1], sample_navigation(
        trained, request, HashingTextEncoder(384), NavGuidance(0.0, 0.0), sample_steps=4)[1][1:-1])


def test_ease_in_starts_a_walk_from_rest_on_the_same_path_and_ends_on_time():
    root = np.zeros((40, 5), np.float32)
    root[:, 0] = np.arange(40) * 0.05
    root[:, 2] = np.sin(np.arange(40) * 0.1)
    heading = np.arange(40) * 0.02
    root[:, 3], root[:, 4] = np.cos(heading), np.sin(heading)
    eased = ease_in(root, 10)
    assert eased.shape == root.shape
    np.testing.assert_allclose(eased[[0, -1]], root[[0, -1]], atol=1e-6)
    speed = np.linalg.norm(np.diff(eased[:, [0, 2]], axis=0), axis=-1)
    assert speed[0] < 0.2 * speed[12] and np.all(np.diff(speed[:10]) > 0)  # from rest, speeding up
    assert np.abs(np.diff(speed[8:13])).max() < 0.01  # no jump where the ramp ends
    np.testing.assert_allclose(np.linalg.norm(eased[:, 3:], axis=-1), 1.0, atol=1e-6)
    assert np.array_equal(ease_in(root[:5], 10), root[:5])  # too short to ease: unchanged
