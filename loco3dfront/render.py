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


def shadow_outlines(mesh: trimesh.Trimesh) -> list[np.ndarray]:
    """Exterior rings (K, 2) of the mesh's top-down shadow in (x, z)."""
    triangles = mesh.triangles[:, :, [0, 2]]
    edge_a, edge_b = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    area = np.abs(edge_a[:, 0] * edge_b[:, 1] - edge_a[:, 1] * edge_b[:, 0])
    shadow = shapely.union_all(shapely.polygons(triangles[area > 1e-10]))
    parts = getattr(shadow, "geoms", [shadow])
    return [np.asarray(p.exterior.coords) for p in parts if isinstance(p, Polygon) and not p.is_empty]


def draw_room(room: Room, floor_map: FloorMap, out: Path, dpi: int = 120) -> Path:
    """Write a PNG: walkable floor white, floor under furniture grey, outside dark; outlines red
    for blocking furniture, blue for the rest; category labels at each model's origin."""
    image = np.where(floor_map.walkable, 1.0, np.where(floor_map.floor, 0.6, 0.2))
    x0, z0 = floor_map.origin
    rows, cols = floor_map.shape
    extent = (x0, x0 + cols * floor_map.resolution, z0, z0 + rows * floor_map.resolution)
    fig, ax = plt.subplots(figsize=(max(4.0, cols / 25), max(4.0, rows / 25)))
    ax.imshow(image, origin="lower", extent=extent, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    for item in room.furniture:
        color = "tab:red" if item.blocks_walking else "tab:blue"
        for ring in shadow_outlines(item.mesh()):
            ax.plot(ring[:, 0], ring[:, 1], color=color, linewidth=0.8)
        x, z = item.to_world[0, 3], item.to_world[2, 3]
        ax.text(x, z, (item.category or "?")[:18], fontsize=5, ha="center", va="center", color=color)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"{room.room_id} ({room.room_type})", fontsize=8)
    ax.set_aspect("equal")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return out
