"""Stick-figure MP4, GIF, contact sheet and strip writers."""

import imageio.v3 as iio
import matplotlib.image
import matplotlib.pyplot as plt
import numpy as np
import pytest
import trimesh

from motion.render import (MAX_TRIANGLE_EDGE, MotionView, evenly_spaced, save_animation, save_contact_sheet,
                           save_strip, split_triangles)
from motion.skeleton import target_skeleton_positions
from tests.helpers.media import video_meta


def walking_figure(frames: int = 5) -> np.ndarray:
    """The skeleton on the floor, its pelvis at x = z = 0 in the first frame, walking 0.4 m along +z."""
    rest = target_skeleton_positions()
    pose = rest - [rest[0, 0], rest[:, 1].min(), rest[0, 2]]
    return pose[None] + np.linspace(0, 0.4, frames)[:, None, None] * np.array([0.0, 0.0, 1.0])


def a_box(centre, extents=(0.5, 0.9, 0.5)) -> np.ndarray:
    box = trimesh.creation.box(extents=extents)
    box.apply_translation(np.asarray(centre) + [0.0, extents[1] / 2, 0.0])
    return box.triangles


def test_mp4_is_h264_yuv420p_at_640_px_with_every_frame(tmp_path):
    out = save_animation(walking_figure(10), tmp_path / "a.mp4", triangles=a_box([0.4, 0.0, 0.3]))
    meta, frames = video_meta(out)
    assert meta["size"] == (640, 640) and meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p")
    assert frames == 10 and meta["fps"] == 20
    assert not list(tmp_path.glob(".*partial*"))  # written to a partial file, renamed at the end


def test_mp4_encoding_failure_is_an_error_naming_the_file(tmp_path):
    out = tmp_path / "missing" / "a.mp4"  # ffmpeg cannot open it
    with pytest.raises(RuntimeError, match=r"missing/a\.mp4: encoding the MP4 .* failed"):
        save_animation(walking_figure(3), out)
    assert not out.exists()


def test_animation_gif_has_every_frame(tmp_path):
    out = save_animation(walking_figure(4), tmp_path / "a.gif")
    assert iio.imread(out, index=None).shape[0] == 4


def test_animation_refuses_other_formats(tmp_path):
    with pytest.raises(ValueError, match=r"a\.avi"):
        save_animation(walking_figure(2), tmp_path / "a.avi")


def test_contact_sheet_has_six_legible_panels_of_frames_spread_over_the_motion(tmp_path):
    assert evenly_spaced(10, 6) == [0, 2, 4, 5, 7, 9]  # the first and the last included
    out = save_contact_sheet(walking_figure(10), tmp_path / "sheet.png", triangles=a_box([0.5, 0.0, 0.2]))
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (2 * 480, 3 * 480)  # 3 x 2 panels of 480 px
    for row in range(2):
        for col in range(3):
            panel = image[row * 480:(row + 1) * 480, col * 480:(col + 1) * 480, :3]
            assert panel.std() > 0.05  # something drawn in each (values in [0, 1])


def render(joints, triangles=None, frame=0):
    fig = plt.figure(figsize=(3, 3), dpi=100)
    ax = fig.add_axes((0, 0, 1, 0.95), projection="3d")
    view = MotionView(ax, joints, triangles)
    view.show(frame)
    fig.canvas.draw()
    picture = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return view, picture


def test_view_shows_the_furniture_in_its_cube_cut_at_the_cube_and_titles_frame_and_time():
    joints = walking_figure(21)
    _, bare = render(joints)
    _, far = render(joints, a_box([5.0, 0.0, 5.0]))  # beyond the cube: not drawn
    view, near = render(joints, a_box([0.3, 0.0, 0.0], extents=(3.0, 0.9, 0.5)), frame=20)
    np.testing.assert_array_equal(far, bare)
    assert (near != bare).any()
    assert view.title.get_text() == "frame 20   1.00 s"
    # The 3 m box reaches past the 1.7 m cube; what is drawn is clamped inside it.
    (x0, x1), (z0, z1) = view.ax.get_xlim(), view.ax.get_ylim()
    assert x1 - x0 == pytest.approx(1.7) and len(view.shown)
    assert view.shown[..., 0].min() == pytest.approx(x0) and view.shown[..., 0].max() == pytest.approx(x1)
    assert (view.shown[..., 1] >= z0).all() and (view.shown[..., 1] <= z1).all()


def test_split_triangles_keeps_the_surface_in_short_edged_pieces():
    triangles = a_box([0.0, 0.0, 0.0], extents=(2.0, 1.0, 0.3))
    pieces = split_triangles(triangles)
    area = lambda t: 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=-1).sum()  # noqa: E731
    assert area(pieces) == pytest.approx(area(triangles))
    assert np.linalg.norm(pieces - np.roll(pieces, 1, axis=1), axis=-1).max() <= MAX_TRIANGLE_EDGE + 1e-9
    assert len(pieces) > len(triangles)


def test_strip_png_has_one_panel_per_frame(tmp_path):
    out = save_strip(walking_figure(), tmp_path / "s.png", num_frames=3)
    image = iio.imread(out)
    assert image.ndim == 3 and image.shape[1] > 2.5 * image.shape[0]  # three panels side by side
    assert image[..., :3].std() > 5  # something was drawn
