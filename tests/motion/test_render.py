"""Stick-figure strip and animation writers."""

import shutil

import imageio.v3 as iio
import numpy as np
import pytest

from motion.render import save_animation, save_strip
from motion.skeleton import target_skeleton_positions


def walking_figure(frames: int = 5) -> np.ndarray:
    pose = target_skeleton_positions() - [0.0, target_skeleton_positions()[:, 1].min(), 0.0]
    return pose[None] + np.linspace(0, 0.4, frames)[:, None, None] * np.array([0.0, 0.0, 1.0])


def test_strip_png_has_one_panel_per_frame(tmp_path):
    out = save_strip(walking_figure(), tmp_path / "s.png", num_frames=3)
    image = iio.imread(out)
    assert image.ndim == 3 and image.shape[1] > 2.5 * image.shape[0]  # three panels side by side
    assert image[..., :3].std() > 5  # something was drawn


def test_animation_gif_has_every_frame(tmp_path):
    out = save_animation(walking_figure(4), tmp_path / "a.gif")
    assert iio.imread(out, index=None).shape[0] == 4


@pytest.mark.skipif(shutil.which("ffmpeg") is not None, reason="ffmpeg is installed")
def test_mp4_without_ffmpeg_is_a_clear_error(tmp_path):
    with pytest.raises(RuntimeError, match="ffmpeg"):
        save_animation(walking_figure(2), tmp_path / "a.mp4")
