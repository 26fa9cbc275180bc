"""Navigation metrics of the paper's Table 1 (root trajectory part) for a split.

Goal errors compare the last frame of a trajectory with the pair's goal pose: xz position (m),
heading (rad, wrapped to [0, π]) and pelvis height (m). The collision ratio is the fraction of
frames whose pelvis, mapped into the room by the pair's `canonical_to_world`, falls on a cell of
the room's `walkable` grid that is not walkable (nearest cell; outside the grid counts as off).
Mirrored pairs use the mirrored room row, as `model.nav.data` does.

Generated samples get two sets of goal errors. The paper's: the last frame of the model's own
final x0 (`root_predicted`, before the sampler imposes the goal). And the arrival errors: the goal
frame extrapolated at constant velocity (position, height, heading) from the two frames before it
in the returned trajectory (`root`), which nothing imposes. A model that leaves its trajectory
short and lets the imposition (or a network that copies its imposed input) pull the last frame
onto the goal passes the first and fails the second; ground truth arrives within millimetres.
Collisions and the pelvis acceleration (jitter) are scored on `root`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from model.core.goal_errors import ARRIVAL_ERRORS, GOAL_ERROR_UNITS, GOAL_ERRORS, arrival_errors, goal_errors
from model.nav.data import NavPairDataset, load_room_maps
from model.nav.floormap import RoomMap
from motion.root import ROOT_DIM

PER_PAIR_COLUMNS = ["sample_id", "num_frames", *GOAL_ERRORS, *ARRIVAL_ERRORS, "off_floor_frames", "collision_ratio",
                    "pelvis_acceleration"]


def pelvis_acceleration(root: np.ndarray) -> float:
    """Mean norm (m per frame²) of the second frame difference of the pelvis xz of `root`
    (N, 5): how much a trajectory jitters (0 for N < 3)."""
    xz = np.asarray(root, dtype=np.float64)[:, [0, 2]]
    if len(xz) < 3:
        return 0.0
    return float(np.linalg.norm(np.diff(xz, 2, axis=0), axis=1).mean())


def world_pelvis_xz(root: np.ndarray, canonical_to_world: np.ndarray) -> np.ndarray:
    """(N, 2) world xz of the pelvis positions of canonical roots (N, 5)."""
    matrix = np.asarray(canonical_to_world, dtype=np.float64).reshape(4, 4)
    world = np.asarray(root, dtype=np.float64)[:, :3] @ matrix[:3, :3].T + matrix[:3, 3]
    return world[:, [0, 2]]


def off_floor(xz: np.ndarray, room: RoomMap) -> np.ndarray:
    """(N,) bool: world xz points whose nearest cell of `room` is not walkable or off the grid."""
    walkable = room.walkable.numpy().astype(bool)
    height, width = walkable.shape
    col = np.floor((xz[:, 0] - room.origin_x) / room.resolution).astype(np.int64)
    row = np.floor((xz[:, 1] - room.origin_z) / room.resolution).astype(np.int64)
    inside = (row >= 0) & (row < height) & (col >= 0) & (col < width)
    result = np.ones(len(xz), dtype=bool)
    result[inside] = ~walkable[row[inside], col[inside]]
    return result


class SplitEvaluator:
    """The pairs of one split with their room maps, loaded once to score several trajectory sets.

    Args:
        data: dataset folder (holding `manifest.json`).
        split: which pairs.
    """

    def __init__(self, data: Path, split: str = "test") -> None:
        self.split = split
        self.dataset = NavPairDataset(data, split)
        pairs = self.dataset.pairs
        self.index = {sid: i for i, sid in enumerate(pairs.sample_ids)}
        self.rooms = load_room_maps(self.dataset.source, set(pairs.room_keys))

    @property
    def skipped(self) -> dict[str, int]:
        """Pairs of the split the dataset reader skipped, by reason."""
        return dict(self.dataset.skipped)

    def ground_truth(self) -> dict[str, np.ndarray]:
        """The split's stored root trajectories (N, 5) by sample id."""
        p = self.dataset.pairs
        return {sid: p.roots[p.offsets[i]: p.offsets[i + 1]] for sid, i in self.index.items()}

    def score(self, roots: dict[str, np.ndarray], predicted: dict[str, np.ndarray] | None = None) -> pd.DataFrame:
        """Per-pair metrics (`PER_PAIR_COLUMNS`): goal errors of `predicted` (default: `roots`
        themselves), arrival errors and collisions of `roots`."""
        p = self.dataset.pairs
        predicted = roots if predicted is None else predicted
        rows = []
        for sid, root in roots.items():
            i = self.index[sid]
            off = off_floor(world_pelvis_xz(root, p.canonical_to_world[i]), self.rooms[p.room_keys[i]])
            rows.append([sid, len(root), *goal_errors(predicted[sid], p.goal[i]), *arrival_errors(root, p.goal[i]),
                         int(off.sum()), float(off.mean()), pelvis_acceleration(root)])
        return pd.DataFrame(rows, columns=PER_PAIR_COLUMNS)

    def read_samples(self, path: Path) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """`root` and `root_predicted` by sample id from a samples Parquet of `model.nav.sample`;
        raises naming the file for unknown pairs, wrong lengths or a missing column."""
        path = Path(path)
        table = pq.read_table(path)
        missing = {"sample_id", "num_frames", "root", "root_predicted"} - set(table.column_names)
        if missing:
            raise ValueError(f"{path}: samples lack columns {sorted(missing)}")
        roots, predicted = {}, {}
        p = self.dataset.pairs
        for row in table.to_pylist():
            sid = row["sample_id"]
            if sid not in self.index:
                raise ValueError(f"{path}: sample {sid!r} is not a pair of split {self.split!r}")
            frames = int(p.lengths[self.index[sid]])
            for name, out in (("root", roots), ("root_predicted", predicted)):
                values = np.asarray(row[name], dtype=np.float32)
                if row["num_frames"] != frames or values.size != frames * ROOT_DIM:
                    raise ValueError(f"{path}: sample {sid!r}: {name} has {values.size} values, "
                                     f"expected {frames} frames x {ROOT_DIM}")
                out[sid] = values.reshape(frames, ROOT_DIM)
        return roots, predicted


def summarise(per_pair: pd.DataFrame) -> dict:
    """Means of the goal and arrival errors over pairs; collision ratio and pelvis acceleration
    pooled over all frames."""
    summary: dict = {"pairs": int(len(per_pair)), "frames": int(per_pair["num_frames"].sum())}
    for prefix in ("", "arrival_"):
        summary.update({f"{prefix}{name}_{unit}": float(per_pair[prefix + name].mean())
                        for name, unit in GOAL_ERROR_UNITS.items()})
    frames = per_pair["num_frames"]
    summary["collision_ratio"] = float(per_pair["off_floor_frames"].sum() / frames.sum())
    accelerated = (frames - 2).clip(lower=0)
    summary["pelvis_acceleration_m_per_frame2"] = float(
        (per_pair["pelvis_acceleration"] * accelerated).sum() / max(int(accelerated.sum()), 1))
    return summary
