"""One clip into up to K rooms: accepted placements become (original, mirrored) pair rows."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from loco3dfront.placement import Placement, PlacementConfig, feet_stay_on_floor, place_in_room
from motion.features import features_to_joints
from motion.geometry import mirror_transform, transform_points
from motion.mirror import mirror_caption, mirror_features, mirror_motion_id
from motion.root import features_to_root
from motion.seeding import item_rng


@dataclass(frozen=True)
class PairConfig:
    """How many rooms per clip and how each placement is tested.

    Args:
        rooms_per_clip: collision-free placements of each clip, in as many rooms of its split
            (the paper: 10).
        max_rooms_tried: rooms tried per clip before it is rejected with fewer placements.
        placement: how one placement in one room is searched and tested.
    """

    rooms_per_clip: int = 10
    max_rooms_tried: int = 40
    placement: PlacementConfig = PlacementConfig()


@dataclass
class ClipPlacements:
    """The rows of one clip, or why it has none, with counters for the report."""

    rows: list[dict] = field(default_factory=list)
    reject_reason: str | None = None
    reject_details: str = ""
    failures: Counter = field(default_factory=Counter)
    candidates_evaluated: int = 0
    body_checks: int = 0


def sample_id(motion_id: str, room_id: str, mirrored: bool) -> str:
    """`<motion_id>@<room_id>`, with `M` on the motion and `#M` on the room when mirrored."""
    return f"{motion_id}@{room_id}{'#M' if mirrored else ''}"


def pair_row(
    motion_id: str, room_id: str, mirrored: bool, texts: list[str], features: np.ndarray,
    canonical_to_world: np.ndarray, fps: float,
) -> dict:
    """A `pairs` row; joints and root are derived from the stored features."""
    joints = features_to_joints(features)
    root = features_to_root(features)
    world = transform_points(canonical_to_world, joints)
    return {
        "sample_id": sample_id(motion_id, room_id, mirrored),
        "motion_id": motion_id,
        "room_id": room_id,
        "mirrored": mirrored,
        "texts": list(texts),
        "fps": float(fps),
        "num_frames": int(len(features)),
        "joints_world": world.astype(np.float32).ravel(),
        "root": root.astype(np.float32).ravel(),
        "features": features.astype(np.float32).ravel(),
        "canonical_to_world": np.asarray(canonical_to_world, dtype=np.float64).ravel(),
        "start_root": root[0].astype(np.float32),
        "goal_root": root[-1].astype(np.float32),
    }


def place_clip(
    motion_id: str,
    texts: list[str],
    features: np.ndarray,
    room_ids: list[str],
    floor_map_of,
    floor_height_of,
    seed: int,
    fps: float,
    config: PairConfig = PairConfig(),
) -> ClipPlacements:
    """Try rooms in a seeded order until `rooms_per_clip` accept the clip.

    Args:
        motion_id: the clip id (not mirrored).
        texts: its captions.
        features: its HumanML3D features (N, 263); the placed joints are recovered from them.
        room_ids: candidate rooms of the clip's split, in a stable order.
        floor_map_of: room id -> FloorMap (non-mirrored).
        floor_height_of: room id -> world y of its floor (the placement is lifted onto it).
        seed: global seed; each (clip, room) attempt has its own generator.
    """
    out = ClipPlacements()
    joints = features_to_joints(features)
    reason = feet_stay_on_floor(joints, config.placement)
    if reason is not None:
        out.reject_reason, out.reject_details = reason, "checked on the recovered joints"
        return out
    order = item_rng(seed, f"rooms:{motion_id}").permutation(len(room_ids))
    mirrored_features = mirror_features(features)
    mirrored_texts = [mirror_caption(t) for t in texts]
    accepted = 0
    for k in order[: config.max_rooms_tried]:
        room_id = room_ids[k]
        result = place_in_room(
            joints, floor_map_of(room_id), item_rng(seed, f"{motion_id}@{room_id}"), config.placement
        )
        out.candidates_evaluated += result.candidates_evaluated
        out.body_checks += result.body_checks
        if not isinstance(result, Placement):
            out.failures[result.reason] += 1
            continue
        to_world = result.canonical_to_world.copy()
        to_world[1, 3] = floor_height_of(room_id)
        out.rows.append(pair_row(motion_id, room_id, False, texts, features, to_world, fps))
        out.rows.append(
            pair_row(mirror_motion_id(motion_id), room_id, True, mirrored_texts, mirrored_features,
                     mirror_transform(to_world), fps)
        )
        accepted += 1
        if accepted == config.rooms_per_clip:
            break
    if accepted == 0:
        out.reject_reason = "no_room_fits"
        out.reject_details = ", ".join(f"{r}={n}" for r, n in sorted(out.failures.items()))
    return out
