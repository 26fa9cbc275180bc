"""Whole-body checks of a generated motion against the room's own meshes: the body inside any
furniture while walking, and whether the person ends seated on the chosen seat."""

from __future__ import annotations

import numpy as np
import trimesh

from model.body.metrics import PENETRATION_DEPTH_M, watertight_chair
from motion.proxy import BodyProxy
from pipelines.generation.scene import Scene
from sampaug.sdf import exact_signed_distance
from sampaug.watertight import ChairRejected

# Metres above the seat surface (straight below it) within which a final pelvis counts as seated:
# the seated pelvis joint sits about 0.1 m above the surface, a standing one 0.4 m or more.
SEATED_PELVIS_ABOVE_SURFACE_M = 0.25
# Furniture whose footprint is farther than this (m) from the walked pelvis path is not checked.
NEAR_PATH_M = 1.5


def _obstacles_near(scene: Scene, path: np.ndarray) -> list:
    """The obstacle furniture of the scene's room whose footprint (its placed mesh's box) lies
    within `NEAR_PATH_M` of a world xz path (n, 2)."""
    near = []
    for item in scene.room.furniture:
        if not item.is_obstacle:
            continue
        low, high = item.mesh().bounds[:, [0, 2]]
        if np.linalg.norm(np.clip(path, low, high) - path, axis=-1).min() <= NEAR_PATH_M:
            near.append(item)
    return near


def _watertight(item) -> trimesh.Trimesh:
    """The item's model made watertight as the chairs are (`sampaug.watertight`, so loose parts
    and holes do not break the sign), placed in the world; raises `ChairRejected`."""
    return watertight_chair(str(item.library.future_dir), item.model_id).copy().apply_transform(item.to_world)


def furniture_near(scene: Scene, path: np.ndarray) -> tuple[list[tuple[str, trimesh.Trimesh]], list[str]]:
    """The obstacle furniture near a world xz path (n, 2) (`_obstacles_near`), as (instance id,
    watertight world-placed mesh) pairs, and the ids of those the repair refused."""
    near, unchecked = [], []
    for item in _obstacles_near(scene, path):
        try:
            near.append((item.instance_id, _watertight(item)))
        except ChairRejected:
            unchecked.append(item.instance_id)
    return near, unchecked


# Metres by which a placed mesh's box is grown before "no body point in it" skips its repair:
# the watertight repair may close a part a little outside the raw mesh's box.
BOX_SLACK_M = 0.05


def furniture_inside(scene: Scene, joints: np.ndarray) -> dict:
    """Frames of a world motion (F, 22, 3) with a body proxy point more than
    `PENETRATION_DEPTH_M` inside any piece of furniture near its path (`_obstacles_near`):
    their fraction, the deepest point (m), the items entered, and the items that could not be
    checked (refused by the watertight repair), by instance id. Only the items with a body
    point in their box (grown by `BOX_SLACK_M`) are repaired and queried: the repair of a
    messy real model takes seconds, and no other item can hold a point."""
    points = BodyProxy.default().pose(joints)
    inside = np.zeros(len(joints), bool)
    deepest, entered, unchecked = 0.0, [], []
    for item in _obstacles_near(scene, joints[:, 0][:, [0, 2]]):
        if not _in_box(points, item.mesh().bounds, BOX_SLACK_M).any():
            continue
        try:
            mesh = _watertight(item)
        except ChairRejected:
            unchecked.append(item.instance_id)
            continue
        signed = _signed_distance_in_box(mesh, points)
        frames = (signed < -PENETRATION_DEPTH_M).any(axis=-1)
        if frames.any():
            entered.append(item.instance_id)
            deepest = max(deepest, float(-signed.min()))
        inside |= frames
    return {"ratio": float(inside.mean()), "deepest_m": deepest, "items": entered, "unchecked_items": unchecked}


def _in_box(points: np.ndarray, bounds: np.ndarray, slack: float = 0.0) -> np.ndarray:
    """(...,) whether each point (..., 3) lies in the box `bounds` (2, 3) grown by `slack`."""
    return ((points >= bounds[0] - slack) & (points <= bounds[1] + slack)).all(axis=-1)


def _signed_distance_in_box(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """`exact_signed_distance` of the points (..., 3) in the mesh's bounding box, +inf for the
    rest (none of which can be inside): most of a walk's points are far from most furniture."""
    boxed = _in_box(points, mesh.bounds)
    signed = np.full(points.shape[:-1], np.inf)
    if boxed.any():
        signed[boxed] = exact_signed_distance(mesh, points[boxed])
    return signed


def seated_on_target(pelvis_to_surface_below_m: float | None) -> bool:
    """Whether the final pelvis is over the chosen seat (a surface of it straight below) and
    close enough above that surface to be sitting on it."""
    return pelvis_to_surface_below_m is not None and pelvis_to_surface_below_m <= SEATED_PELVIS_ABOVE_SURFACE_M
