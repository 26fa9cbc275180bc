"""Drawing one built sample: the fitted chair with the body at a seated frame, front and side."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from contract.dataset import open_dataset
from contract.tables import SAMPAUG
from motion.proxy import BodyProxy
from motion.skeleton import KINEMATIC_CHAIN
from sampaug.objects import placed_chair

REGION_COLOURS = {"buttocks": "tab:red", "thighs": "tab:orange", "back": "tab:purple"}


def _view_axes(object_to_world: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Horizontal/vertical axes of the front view (looking at the chair's front) and the side
    view (the chair's front to the right)."""
    front = object_to_world[:3, :3] @ np.array([0.0, 0.0, 1.0])
    front[1] = 0.0
    front /= max(np.linalg.norm(front), 1e-9)
    right = np.array([front[2], 0.0, -front[0]])  # the chair's right seen from the front
    up = np.array([0.0, 1.0, 0.0])
    return {"front": (-right, up), "side": (front, up)}


def draw_sample(mesh: trimesh.Trimesh, joints: np.ndarray, object_to_world: np.ndarray, title: str,
                out: Path) -> Path:
    """Front and side views of a placed chair `mesh` (world frame) and one pose `joints` (22, 3)."""
    import matplotlib  # noqa: PLC0415 - only when drawing

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    from matplotlib.collections import PolyCollection  # noqa: PLC0415

    proxy = BodyProxy.default()
    points = proxy.pose(joints)
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.5))
    for ax, (name, (horizontal, vertical)) in zip(axes, _view_axes(object_to_world).items()):
        project = lambda p: np.stack([p @ horizontal, p @ vertical], axis=-1)  # noqa: E731
        ax.add_collection(PolyCollection(project(mesh.vertices[mesh.faces]), facecolors="tab:blue",
                                         edgecolors="none", alpha=0.08))
        other = np.ones(len(points), bool)
        for region, colour in REGION_COLOURS.items():
            mask = proxy.region_mask(region)
            other &= ~mask
            ax.scatter(*project(points[mask]).T, s=4, c=colour, label=region)
        ax.scatter(*project(points[other]).T, s=2, c="0.6")
        for chain in KINEMATIC_CHAIN:
            ax.plot(*project(joints[list(chain)]).T, c="k", lw=1.5)
        ax.axhline(0.0, c="0.3", lw=0.8)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_title(f"{name} view")
    axes[0].legend(loc="upper right", fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def inspect_sample(dataset: Path, sample_id: str, out: Path) -> Path:
    """Write the PNG of sample `sample_id` of the SAMP augmentation in folder `dataset` at the
    middle of its seated frames; KeyError if there is no such sample."""
    built = open_dataset(dataset, SAMPAUG)
    row = built.row("interactions", sample_id=sample_id)
    table = built.schema("interactions")
    transform = table.array(row, "object_to_world").astype(np.float64)
    mesh = placed_chair(built.source_folder("future"), row["model_id"], transform)
    joints = table.array(row, "joints_world").astype(np.float64)
    seated = row["seated_frames"]
    frame = seated[len(seated) // 2] if seated else 0
    title = f"{sample_id} ({row['segment_type']}, frame {frame}, {row['object_category']})\n{row['texts'][0]}"
    return draw_sample(mesh, joints[frame], transform, title, out)
