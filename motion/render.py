"""Stick-figure renderings of joint sequences: a GIF/MP4 animation and a multi-frame strip PNG."""

from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from motion.skeleton import KINEMATIC_CHAIN  # noqa: E402

# Chain colours: right leg, left leg, spine, right arm, left arm (left limbs blue, right red).
CHAIN_COLORS = ("#d62728", "#1f77b4", "#333333", "#ff7f0e", "#17becf")
HALF_EXTENT = 0.85


MAX_SCENE_TRIANGLES = 3000


def _draw(ax: plt.Axes, joints: np.ndarray, frame: int, trail: np.ndarray | None,
          centre: np.ndarray, triangles: np.ndarray | None = None) -> None:
    """One frame on a 3-D axis; matplotlib's z is our y (up). `triangles` (K, 3, 3): scene
    geometry drawn translucent behind the skeleton."""
    ax.cla()
    ax.set_xlim(centre[0] - HALF_EXTENT, centre[0] + HALF_EXTENT)
    ax.set_ylim(centre[2] - HALF_EXTENT, centre[2] + HALF_EXTENT)
    ax.set_zlim(0, 2 * HALF_EXTENT)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])
    gx, gz = np.meshgrid(np.linspace(centre[0] - 1, centre[0] + 1, 5),
                         np.linspace(centre[2] - 1, centre[2] + 1, 5))
    ax.plot_wireframe(gx, gz, np.zeros_like(gx), color="#cccccc", linewidth=0.5)
    if triangles is not None and len(triangles):
        ax.add_collection3d(Poly3DCollection(triangles[:, :, [0, 2, 1]], facecolor="#c8a27a", edgecolor="none",
                                             alpha=0.35))
    if trail is not None:
        ax.plot(trail[:, 0], trail[:, 2], np.zeros(len(trail)), color="#999999", linewidth=0.8)
    pose = joints[frame]
    for chain, color in zip(KINEMATIC_CHAIN, CHAIN_COLORS):
        pts = pose[list(chain)]
        ax.plot(pts[:, 0], pts[:, 2], pts[:, 1], color=color, linewidth=2.5)
    ax.set_title(f"frame {frame}", fontsize=8)


def save_strip(joints: np.ndarray, out: str | Path, num_frames: int = 8,
               frames: list[int] | None = None, elev: float = 12.0, azim: float = -60.0) -> Path:
    """A row of `num_frames` evenly spaced frames (or the given `frames`) as a PNG."""
    joints = np.asarray(joints)
    frames = frames or list(np.linspace(0, len(joints) - 1, num_frames).round().astype(int))
    fig = plt.figure(figsize=(3.2 * len(frames), 3.6))
    for k, frame in enumerate(frames):
        ax = fig.add_subplot(1, len(frames), k + 1, projection="3d")
        ax.view_init(elev=elev, azim=azim)
        _draw(ax, joints, frame, joints[:, 0], joints[frame, 0])
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def save_animation(joints: np.ndarray, out: str | Path, fps: int = 20, elev: float = 12.0,
                   azim: float = -60.0, triangles: np.ndarray | None = None) -> Path:
    """A GIF (or MP4 when the name ends in .mp4 and ffmpeg exists) following the pelvis, with
    optional scene `triangles` (K, 3, 3) world metres (evenly thinned to `MAX_SCENE_TRIANGLES`)."""
    joints = np.asarray(joints)
    if triangles is not None and len(triangles) > MAX_SCENE_TRIANGLES:
        triangles = triangles[:: -(-len(triangles) // MAX_SCENE_TRIANGLES)]
    out = Path(out)
    if out.suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise RuntimeError(f"{out}: writing MP4 needs ffmpeg on PATH; use a .gif name")
    fig = plt.figure(figsize=(4, 4))
    ax = fig.add_subplot(projection="3d")
    ax.view_init(elev=elev, azim=azim)

    def update(frame: int) -> None:
        _draw(ax, joints, frame, joints[:, 0], joints[frame, 0], triangles)

    anim = FuncAnimation(fig, update, frames=len(joints))
    writer = FFMpegWriter(fps=fps) if out.suffix == ".mp4" else PillowWriter(fps=fps)
    anim.save(out, writer=writer, dpi=60)
    plt.close(fig)
    return out
