"""Stick-figure renderings of joint sequences among scene geometry: an MP4 (or GIF) animation and
PNGs of a few frames (a contact sheet, a strip). Every frame of each is drawn by `MotionView`.

The MP4 is H.264 (yuv420p, what browsers and players open) through the ffmpeg binary that the
`imageio-ffmpeg` package ships: nothing to install on the system.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import imageio_ffmpeg
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection  # noqa: E402
from PIL import Image  # noqa: E402

from motion.skeleton import KINEMATIC_CHAIN  # noqa: E402

# Chain colours: right leg, left leg, spine, right arm, left arm (left limbs blue, right red).
CHAIN_COLORS = ("#d62728", "#1f77b4", "#333333", "#ff7f0e", "#17becf")
HALF_EXTENT = 0.85  # the view: a cube of 2 x HALF_EXTENT metres on the floor, following the pelvis
GRID_STEP = 0.5  # floor grid (world-fixed, metres): the feet's motion over the floor shows
MAX_TRIANGLE_EDGE = 0.4  # scene triangles are split to this (metres): the view clamps them to its cube
MAX_SCENE_TRIANGLES = 3000  # drawn per frame (evenly thinned beyond)
VIDEO_SIZE = 640  # MP4 frame side (pixels)
GIF_SIZE = 320
PANEL_SIZE = 480  # contact sheet panel side (pixels)
DPI = 100


def split_triangles(triangles: np.ndarray, max_edge: float = MAX_TRIANGLE_EDGE) -> np.ndarray:
    """(K, 3, 3) triangles bisected on their longest edge until no edge is longer than `max_edge`:
    the same surface, in pieces small enough that keeping those inside a view cuts it cleanly."""
    done, todo = [], np.asarray(triangles, np.float64).reshape(-1, 3, 3)
    while len(todo):
        edges = np.linalg.norm(todo - np.roll(todo, -1, axis=1), axis=-1)  # edge k: vertex k -> k + 1
        small = edges.max(axis=1) <= max_edge
        done.append(todo[small])
        todo, longest = todo[~small], edges[~small].argmax(axis=1)
        todo = np.take_along_axis(todo, ((longest[:, None] + np.arange(3)) % 3)[..., None], axis=1)
        middle = (todo[:, 0] + todo[:, 1]) / 2  # the longest edge is now 0 -> 1
        todo = np.concatenate([np.stack([todo[:, 0], middle, todo[:, 2]], axis=1),
                               np.stack([middle, todo[:, 1], todo[:, 2]], axis=1)])
    return np.concatenate(done) if done else np.zeros((0, 3, 3))


class MotionView:
    """One 3-D axis that shows a motion (N, 22, 3) (metres, y up) frame by frame: a cube of
    2 x `HALF_EXTENT` m following the pelvis, with the floor grid, the pelvis trail on the floor,
    the scene `triangles` (K, 3, 3) inside the cube (translucent) and the skeleton on top, titled
    with the frame index and its time. The artists are made once; `show(frame)` moves them
    (`shown`: the triangles it drew, matplotlib axes order x, z, y)."""

    def __init__(self, ax, joints: np.ndarray, triangles: np.ndarray | None = None, fps: float = 20.0,
                 elev: float = 12.0, azim: float = -60.0, fontsize: float = 12.0, linewidth: float = 2.5):
        self.ax, self.joints, self.fps = ax, np.asarray(joints, np.float64), float(fps)
        scene = split_triangles(triangles) if triangles is not None and len(triangles) else np.zeros((0, 3, 3))
        self.triangles = scene[:, :, [0, 2, 1]]  # matplotlib's z is our y (up)
        self.lows, self.highs = self.triangles.min(axis=1), self.triangles.max(axis=1)
        self.shown = self.triangles[:0]
        ax.view_init(elev=elev, azim=azim)
        ax.set_box_aspect((1, 1, 1), zoom=1.15)
        ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])
        ax.set_zlim(0, 2 * HALF_EXTENT)
        ax.computed_zorder = False  # the skeleton is drawn over the furniture it may be inside
        self.grid = ax.add_collection3d(Line3DCollection([], colors="#cccccc", linewidths=0.6, zorder=1),
                                        autolim=False)
        self.scene = ax.add_collection3d(Poly3DCollection([], facecolor="#c8a27a", edgecolor="none", alpha=0.35,
                                                          zorder=2), autolim=False) if len(scene) else None
        self.trail = ax.plot([], [], [], color="#999999", linewidth=0.8 * linewidth / 2.5, zorder=3)[0]
        self.bones = [ax.plot([], [], [], color=color, linewidth=linewidth, solid_capstyle="round", zorder=4)[0]
                      for color in CHAIN_COLORS[:len(KINEMATIC_CHAIN)]]
        self.title = ax.set_title("", fontsize=fontsize)

    def show(self, frame: int) -> None:
        x, z = self.joints[frame, 0, [0, 2]]
        lo, hi = np.array([x, z]) - HALF_EXTENT, np.array([x, z]) + HALF_EXTENT
        self.ax.set_xlim(lo[0], hi[0])
        self.ax.set_ylim(lo[1], hi[1])
        xs = np.arange(np.ceil(lo[0] / GRID_STEP), np.floor(hi[0] / GRID_STEP) + 1) * GRID_STEP
        zs = np.arange(np.ceil(lo[1] / GRID_STEP), np.floor(hi[1] / GRID_STEP) + 1) * GRID_STEP
        self.grid.set_segments([[(v, lo[1], 0), (v, hi[1], 0)] for v in xs] +
                               [[(lo[0], v, 0), (hi[0], v, 0)] for v in zs])
        if self.scene is not None:
            # The triangles that reach into the cube, their vertices clamped to it: cut along its faces.
            box_lo, box_hi = np.array([lo[0], lo[1], 0.0]), np.array([hi[0], hi[1], 2 * HALF_EXTENT])
            reach = ((self.lows <= box_hi) & (self.highs >= box_lo)).all(axis=1)
            shown = np.clip(self.triangles[reach], box_lo, box_hi)
            self.shown = shown[:: -(-len(shown) // MAX_SCENE_TRIANGLES)] if len(shown) else shown
            self.scene.set_verts(self.shown)
        trail = self.joints[:, 0].copy()
        trail[(np.abs(trail[:, [0, 2]] - [x, z]) > HALF_EXTENT).any(axis=1)] = np.nan
        self.trail.set_data_3d(trail[:, 0], trail[:, 2], np.zeros(len(trail)))
        pose = self.joints[frame]
        for line, chain in zip(self.bones, KINEMATIC_CHAIN):
            pts = pose[list(chain)]
            line.set_data_3d(pts[:, 0], pts[:, 2], pts[:, 1])
        self.title.set_text(f"frame {frame}   {frame / self.fps:.2f} s")


def _frames(joints: np.ndarray, size: int, fps: float, elev: float, azim: float,
            triangles: np.ndarray | None) -> Iterator[np.ndarray]:
    """The (size, size, 4) uint8 RGBA picture of every frame (the canvas's own buffer: use it before the next)."""
    fig = plt.figure(figsize=(size / DPI, size / DPI), dpi=DPI)
    try:
        ax = fig.add_axes((0.0, 0.0, 1.0, 0.95), projection="3d")
        view = MotionView(ax, joints, triangles, fps, elev, azim, fontsize=12 * size / 640)
        for frame in range(len(joints)):
            view.show(frame)
            fig.canvas.draw()
            yield np.asarray(fig.canvas.buffer_rgba())
    finally:
        plt.close(fig)


def _encode_mp4(frames: Iterable[np.ndarray], out: Path, size: int, fps: float) -> None:
    """H.264 yuv420p through imageio-ffmpeg's binary, to a partial file renamed at the end."""
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    partial = out.with_name(f".{out.name}.partial")
    cmd = [exe, "-y", "-v", "error", "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{size}x{size}", "-r", f"{fps:g}",
           "-i", "-", "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-preset", "veryfast", "-crf", "23",
           "-movflags", "+faststart", "-f", "mp4", str(partial)]
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=log)
        try:
            for picture in frames:
                proc.stdin.write(memoryview(np.ascontiguousarray(picture)))
        except BrokenPipeError:
            pass  # ffmpeg stopped: its exit status and log say why
        except BaseException:
            proc.kill()
            proc.wait()
            partial.unlink(missing_ok=True)
            raise
        with contextlib.suppress(BrokenPipeError):
            proc.stdin.close()
        status = proc.wait()
        if status != 0:
            partial.unlink(missing_ok=True)
            log.seek(0)
            message = log.read().decode(errors="replace").strip()[-800:]
            raise RuntimeError(f"{out}: encoding the MP4 with {exe} failed (exit status {status}): {message}")
    os.replace(partial, out)


def save_animation(joints: np.ndarray, out: str | Path, fps: int = 20, elev: float = 12.0,
                   azim: float = -60.0, triangles: np.ndarray | None = None, size: int | None = None) -> Path:
    """An MP4 (H.264 yuv420p, `size` x `size` px, `VIDEO_SIZE` by default) or, for a .gif name,
    a GIF (`GIF_SIZE`: every frame is held in memory) of every frame following the pelvis, with
    optional scene `triangles` (K, 3, 3) world metres; a `RuntimeError` naming `out` if the
    encoding fails."""
    joints, out = np.asarray(joints), Path(out)
    if out.suffix not in (".mp4", ".gif"):
        raise ValueError(f"{out}: an animation is .mp4 or .gif")
    size = size or (VIDEO_SIZE if out.suffix == ".mp4" else GIF_SIZE)
    if size % 2:
        raise ValueError(f"size {size}: H.264 yuv420p needs an even frame side")
    with contextlib.closing(_frames(joints, size, fps, elev, azim, triangles)) as frames:
        if out.suffix == ".mp4":
            _encode_mp4(frames, out, size, fps)
            return out
        pictures = [Image.fromarray(picture[..., :3]).quantize(colors=128) for picture in frames]
    pictures[0].save(out, save_all=True, append_images=pictures[1:], duration=round(1000 / fps), loop=0)
    return out


def evenly_spaced(num_frames: int, count: int) -> list[int]:
    """`count` frame indices evenly spaced over `num_frames`, the first and the last included."""
    return [int(i) for i in np.linspace(0, num_frames - 1, count).round()]


def save_frames(joints: np.ndarray, out: str | Path, frames: Sequence[int], columns: int, fps: float = 20.0,
                elev: float = 12.0, azim: float = -60.0, triangles: np.ndarray | None = None,
                panel: int = PANEL_SIZE) -> Path:
    """A PNG of the given `frames` in a grid of `columns`, each panel `panel` px square and drawn
    as the video draws it (`MotionView`)."""
    joints, frames = np.asarray(joints), list(frames)
    rows = -(-len(frames) // columns)
    fig = plt.figure(figsize=(columns * panel / DPI, rows * panel / DPI), dpi=DPI)
    try:
        for k, frame in enumerate(frames):
            row, col = divmod(k, columns)
            ax = fig.add_axes((col / columns, 1 - (row + 1) / rows, 1 / columns, 0.95 / rows), projection="3d")
            MotionView(ax, joints, triangles, fps, elev, azim, fontsize=12 * panel / 640,
                       linewidth=2.5 * max(1.0, panel / 480)).show(frame)
        out = Path(out)
        fig.savefig(out, dpi=DPI)
    finally:
        plt.close(fig)
    return out


def save_contact_sheet(joints: np.ndarray, out: str | Path, num_frames: int = 6, columns: int = 3,
                       fps: float = 20.0, triangles: np.ndarray | None = None, panel: int = PANEL_SIZE,
                       elev: float = 12.0, azim: float = -60.0) -> Path:
    """`num_frames` frames evenly spaced over the motion (the first and the last included) as a
    PNG grid of `columns` (6 frames: 3 x 2 panels of `panel` px)."""
    return save_frames(joints, out, evenly_spaced(len(joints), num_frames), columns, fps, elev, azim, triangles,
                       panel)


def save_strip(joints: np.ndarray, out: str | Path, num_frames: int = 8,
               frames: list[int] | None = None, elev: float = 12.0, azim: float = -60.0) -> Path:
    """A row of `num_frames` evenly spaced frames (or the given `frames`) as a PNG."""
    frames = frames or evenly_spaced(len(joints), num_frames)
    return save_frames(joints, out, frames, len(frames), elev=elev, azim=azim, panel=320)
