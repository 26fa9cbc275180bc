"""What `generate` writes beside the motion: its metrics and its files (see `pipelines.generation.run`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import open3d as o3d  # noqa: E402

from contract.atomic import atomic_write_json  # noqa: E402
from loco3dfront.render import plot_room, shadow_outlines  # noqa: E402
from model.body.metrics import penetration  # noqa: E402
from motion.formats.bvh import write_bvh_from_joints  # noqa: E402
from motion.proxy import BodyProxy  # noqa: E402
from motion.skeleton import JOINT_NAMES  # noqa: E402
from motion.render import save_animation, save_contact_sheet  # noqa: E402
from pipelines.generation.collisions import furniture_inside, seated_on_target  # noqa: E402
from pipelines.generation.scene import Scene  # noqa: E402
from sampaug.sdf import raycasting_scene  # noqa: E402

JOIN_WINDOW = 5
# How much faster than just before a join the motion may move through it (`join_check`).
JOIN_SPEED_UP = 1.5


def join_check(joints: np.ndarray, join: int, next_start: np.ndarray, overlap: int = 0) -> dict[str, float]:
    """The pelvis and joint-position steps from frame `join - 1` (the frame the next stage
    starts from) through `overlap` frames of crossfade (`model.body.crossfade`) and
    `JOIN_WINDOW` frames after it, against the largest steps of the motion on either side of
    that stretch (the `JOIN_WINDOW` frames before it and after it; the acceptance: at most
    `JOIN_SPEED_UP` times those, so that a jump spread over the frames after the join fails
    too, and a start from rest, e.g. standing up, is judged by the motion it goes on to), where
    the stretch's largest joint step is (its joint and its step from the join's frame), and
    how far the next stage's own first frame `next_start` (22, 3) lies from the frame it starts
    from (0: the stages meet)."""
    if join < 2:
        raise ValueError(f"a join at frame {join} has no frames before it to compare with")
    steps = np.linalg.norm(np.diff(joints, axis=0), axis=-1)  # (N - 1, 22): step k goes k -> k + 1
    at, length = join - 1, overlap + JOIN_WINDOW + 1
    stretch = steps[at:at + length]
    around = np.concatenate([steps[max(at - JOIN_WINDOW, 0):at], steps[at + length:at + length + JOIN_WINDOW]])
    pelvis, joint = float(stretch[:, 0].max()), float(stretch.max())
    pelvis_around, joint_around = float(around[:, 0].max()), float(around.max())
    worst_step, worst_joint = np.unravel_index(int(np.argmax(stretch)), stretch.shape)
    return {"frame": join, "overlap_frames": overlap, "pelvis_step_m": float(steps[at, 0]),
            "joint_step_m": float(steps[at].max()), "pelvis_step_max_m": pelvis, "joint_step_max_m": joint,
            "pelvis_step_max_around_m": pelvis_around, "joint_step_max_around_m": joint_around,
            "joint_step_max_joint": JOINT_NAMES[int(worst_joint)], "joint_step_max_offset": int(worst_step),
            "smooth": bool(pelvis <= JOIN_SPEED_UP * pelvis_around and joint <= JOIN_SPEED_UP * joint_around),
            "start_offset_m": float(np.linalg.norm(next_start - joints[join - 1], axis=-1).max())}


def seated_check(scene: Scene, pelvis: np.ndarray) -> dict[str, float | bool]:
    """An independent check with open3d: a ray cast straight down from the final pelvis meets
    the chosen chair, how far below the pelvis the surface it meets lies, and whether that is
    sitting on it (`seated_on_target`)."""
    rays = np.array([[*pelvis, 0.0, -1.0, 0.0]], np.float32)
    hit = float(raycasting_scene(scene.chair_mesh).cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()[0])
    below = hit if np.isfinite(hit) else None
    return {"pelvis_above_chair": bool(np.isfinite(hit)), "pelvis_to_surface_below_m": below,
            "seated_on_target": seated_on_target(below), "seat_height_m": float(scene.seat.height)}


def walk_metrics(scene: Scene, joints: np.ndarray, predicted_world: np.ndarray, lifted_joints: np.ndarray,
                 root: np.ndarray) -> dict:
    """The metrics of a walk: its frames of the joined world motion (F, 22, 3), the navigation
    model's own world pelvis path (F, 3), the lifted joints and the trajectory they were lifted
    along (canonical)."""
    nav = joints[:, 0]
    goal = scene.nav_goal.position[[0, 2]]
    return {
        "navigation": {
            "arrival_error_m": float(np.linalg.norm(predicted_world[-1, [0, 2]] - goal)),
            "collision_ratio": float(1.0 - scene.floor_map.is_walkable(nav[:, [0, 2]]).mean()),
            # The whole body against the room's meshes, while walking (the interaction's seat apart).
            "body_in_furniture": furniture_inside(scene, joints),
            "route_length_m": float(np.linalg.norm(np.diff(scene.route, axis=0), axis=-1).sum()),
            "walking_speed_m_s": scene.speed,
        },
        "lifting": {"pelvis_off_trajectory_m": float(np.abs(lifted_joints[:, 0] - root[:, :3]).max())},
    }


def sit_metrics(scene: Scene, joints: np.ndarray) -> dict:
    """The metrics of sitting down: its frames of the joined world motion (F, 22, 3), from the
    frame it starts from."""
    pelvis = joints[:, 0]
    depth, ratio = penetration(scene.chair_mesh, BodyProxy.default().pose(joints))
    return {
        "seated_pelvis_error_m": float(np.linalg.norm(pelvis[-1] - scene.seated.position)),
        # The sampler imposes the goal pelvis on the last frame: a model that stops short snaps.
        "last_pelvis_step_m": float(np.linalg.norm(pelvis[-1] - pelvis[-2])),
        "pelvis_step_max_before_m": float(np.linalg.norm(np.diff(pelvis[-JOIN_WINDOW - 2:-1], axis=0), axis=-1).max()),
        "penetration_m": depth, "penetration_ratio": ratio, **seated_check(scene, pelvis[-1]),
        "pelvis_off_floor_ratio": off_floor(scene, pelvis),
    }


def stand_up_metrics(scene: Scene, joints: np.ndarray, goal: np.ndarray) -> dict:
    """The metrics of standing up from the scene's seat to the world pelvis `goal` (3,)."""
    pelvis = joints[:, 0]
    depth, ratio = penetration(scene.chair_mesh, BodyProxy.default().pose(joints))
    return {"standing_pelvis_error_m": float(np.linalg.norm(pelvis[-1] - goal)),
            "pelvis_height_m": float(pelvis[-1, 1] - scene.room.floor_height),
            "on_free_floor": bool(scene.floor_map.is_walkable(pelvis[-1:, [0, 2]])[0]),
            "penetration_m": depth, "penetration_ratio": ratio, "pelvis_off_floor_ratio": off_floor(scene, pelvis)}


def off_floor(scene: Scene, pelvis: np.ndarray) -> float:
    """The fraction of frames whose pelvis (F, 3) is off the room's floor (through a wall): the
    interactions' own paths, which nothing keeps on the floor map."""
    return float(1.0 - scene.floor_map.is_floor(pelvis[:, [0, 2]]).mean())


def draw_topdown(scenes: list[Scene], joints: np.ndarray, out: Path) -> Path:
    """The floor map and furniture, the routes of the walks, the pelvis coloured by time, the
    seats and the start (`scenes`: the legs' scenes, the first one's start)."""
    first = scenes[0]
    rows, cols = first.floor_map.shape
    fig, ax = plt.subplots(figsize=(max(4.0, cols / 25), max(4.0, rows / 25)))
    plot_room(ax, first.room, first.floor_map)
    routes = [s.route for s in scenes if len(s.route)]
    for k, route in enumerate(dict((r.tobytes(), r) for r in routes).values()):
        ax.plot(route[:, 0], route[:, 1], "--", color="tab:green", linewidth=1, label="route" if k == 0 else None)
    trail = ax.scatter(joints[:, 0, 0], joints[:, 0, 2], c=np.arange(len(joints)) / 20.0, s=4, cmap="viridis")
    fig.colorbar(trail, ax=ax, label="time (s)", shrink=0.7)
    seats = {s.chair.instance_id: s for s in scenes if s.chair is not None}
    for k, scene in enumerate(seats.values()):
        for ring in shadow_outlines(scene.chair_mesh):
            ax.fill(ring[:, 0], ring[:, 1], color="tab:orange", alpha=0.5)
        ax.plot(*scene.seat.centre, "*", color="tab:orange", markersize=10, label="seat" if k == 0 else None)
    ax.plot(first.start.position[0], first.start.position[2], "o", color="tab:purple", label="start")
    ax.legend(fontsize=6, loc="upper right")
    out = Path(out)
    # Not bbox_inches="tight": its second layout pass was 40% of the drawing, and the default
    # margins hold the axis labels and the colour bar.
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def write_outputs(cfg, scenes: list[Scene], joints: np.ndarray, features: np.ndarray) -> dict[str, Path]:
    """Write the folder's files but report.json and the video; returns them by name."""
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    files = {"motion": out / "motion.npy", "features": out / "features.npy", "bvh": out / "motion.bvh",
             "topdown": out / "topdown.png", "config": out / "config.json"}
    np.save(files["motion"], joints)
    np.save(files["features"], features)
    write_bvh_from_joints(files["bvh"], joints, 20.0)
    draw_topdown(scenes, joints, files["topdown"])
    atomic_write_json(files["config"], {k: str(v) if isinstance(v, Path) else v
                                        for k, v in dataclasses.asdict(cfg).items()})
    return files


def write_video(scene: Scene, joints: np.ndarray, out: Path, fps: float = 20.0) -> dict[str, Path]:
    """`out`/motion.mp4 (H.264, 640 px) and `out`/contact_sheet.png (6 frames evenly spaced, the
    first and the last included, 3 x 2 panels of 480 px), both the skeleton among the furniture
    within 2 m of its path drawn the same way (`motion.render.MotionView`); returns them by name."""
    near = [item.mesh().triangles for item in scene.room.furniture
            if np.linalg.norm(item.to_world[[0, 2], 3] - joints[:, 0][:, [0, 2]], axis=-1).min() < 2.0]
    triangles = np.concatenate(near) if near else None
    out = Path(out)
    return {"video": save_animation(joints, out / "motion.mp4", fps=fps, triangles=triangles),
            "contact_sheet": save_contact_sheet(joints, out / "contact_sheet.png", fps=fps, triangles=triangles)}
