"""Drawing a room's floor map with furniture outlines and labels (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import shapely  # noqa: E402
import trimesh  # noqa: E402
from shapely.geometry import Polygon  # noqa: E402

from loco3dfront.floormap import FloorMap  # noqa: E402
from loco3dfront.scene import Room  # noqa: E402
from motion.skeleton import LEFT_FOOT, RIGHT_FOOT  # noqa: E402


def shadow_outlines(mesh: trimesh.Trimesh) -> list[np.ndarray]:
    """Exterior rings (K, 2) of the mesh's top-down shadow in (x, z)."""
    triangles = mesh.triangles[:, :, [0, 2]]
    edge_a, edge_b = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    area = np.abs(edge_a[:, 0] * edge_b[:, 1] - edge_a[:, 1] * edge_b[:, 0])
    shadow = shapely.union_all(shapely.polygons(triangles[area > 1e-10]))
    parts = getattr(shadow, "geoms", [shadow])
    return [np.asarray(p.exterior.coords) for p in parts if isinstance(p, Polygon) and not p.is_empty]


def plot_room(ax, room: Room, floor_map: FloorMap) -> None:
    """Walkable floor white, floor under furniture grey, outside dark; outlines red for blocking
    furniture, blue for the rest; category labels at each model's origin."""
    image = np.where(floor_map.walkable, 1.0, np.where(floor_map.floor, 0.6, 0.2))
    x0, z0 = floor_map.origin
    rows, cols = floor_map.shape
    extent = (x0, x0 + cols * floor_map.resolution, z0, z0 + rows * floor_map.resolution)
    ax.imshow(image, origin="lower", extent=extent, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    for item in room.furniture:
        color = "tab:red" if item.blocks_walking else "tab:blue"
        for ring in shadow_outlines(item.mesh()):
            ax.plot(ring[:, 0], ring[:, 1], color=color, linewidth=0.8)
        x, z = item.to_world[0, 3], item.to_world[2, 3]
        ax.text(x, z, (item.category or "?")[:18], fontsize=5, ha="center", va="center", color=color)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_aspect("equal")


def _figure(floor_map: FloorMap):
    rows, cols = floor_map.shape
    return plt.subplots(figsize=(max(4.0, cols / 25), max(4.0, rows / 25)))


def _save(fig, out: Path, dpi: int) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return out


def draw_room(room: Room, floor_map: FloorMap, out: Path, dpi: int = 120) -> Path:
    """Write a PNG of the room's floor map with furniture outlines and labels."""
    fig, ax = _figure(floor_map)
    plot_room(ax, room, floor_map)
    ax.set_title(f"{room.room_id} ({room.room_type})", fontsize=8)
    return _save(fig, out, dpi)


def draw_pair(
    room: Room, floor_map: FloorMap, joints_world: np.ndarray, root: np.ndarray,
    canonical_to_world: np.ndarray, title: str, out: Path, dpi: int = 120,
) -> Path:
    """Write a PNG of a placed pair: the room, the pelvis path, foot positions, and start (green)
    and goal (red) arrows pointing along the pelvis heading."""
    fig, ax = _figure(floor_map)
    plot_room(ax, room, floor_map)
    for joint, color in ((LEFT_FOOT, "tab:orange"), (RIGHT_FOOT, "tab:purple")):
        ax.scatter(joints_world[:, joint, 0], joints_world[:, joint, 2], s=2, color=color, zorder=3)
    ax.plot(joints_world[:, 0, 0], joints_world[:, 0, 2], color="black", linewidth=1.2, zorder=4)
    rotation = canonical_to_world[:3, :3]
    for index, color in ((0, "tab:green"), (-1, "tab:red")):
        heading = rotation @ np.array([root[index, 4], 0.0, root[index, 3]])  # (sin, 0, cos)
        x, z = joints_world[index, 0, 0], joints_world[index, 0, 2]
        ax.arrow(x, z, 0.4 * heading[0], 0.4 * heading[2], width=0.03, color=color, zorder=5)
    ax.set_title(title, fontsize=8)
    return _save(fig, out, dpi)
