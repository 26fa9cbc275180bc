"""Metrics of generated whole bodies (paper §4.2): interaction goal errors, penetration against
the chair, foot skating, and how closely a lifted body follows its trajectory; and whether the
body is a body (`QUALITY`): frames off the dataset's skeleton, frames of an implausible pose
(`motion.quality.implausible_frames`) and how far its features agree with one another
(`motion.quality.feature_consistency`), for the output body and, where a samples file has them,
the network's own joints (`network_` columns).

Penetration is measured against the exact chair mesh, made watertight as the build makes it
(`sampaug.watertight.make_watertight`) and placed by the row's `object_to_world`, with the body
as the project's body-surface proxy points (`motion.proxy.BodyProxy`); the paper uses SMPL
vertices, which need the licensed SMPL model. The goal errors are those of the frame the
trajectory arrives at (`model.core.goal_errors.arrival_errors`: the last frame extrapolated from the two
before it), which the imposed goal cannot pass.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
import trimesh

from loco3dfront.meshes import RAW_MODEL_NAME, load_obj
from model.core.goal_errors import GOAL_ERRORS, arrival_errors
from motion.proxy import BodyProxy
from motion.quality import feature_consistency, foot_skating_ratio, implausible_frames, off_skeleton_frames
from sampaug.sdf import exact_signed_distance
from sampaug.watertight import make_watertight

PENETRATION_DEPTH_M = 0.03
INTERACTION_COLUMNS = ["sample_id", "num_frames", *GOAL_ERRORS, "penetration_m", "penetrating_frame",
                       "foot_skating_ratio"]
# Per sample: frame counts of each check, and the features' agreement (metres).
IMPLAUSIBLE = ("knee_backwards", "elbow_folded", "hip_range", "shoulder_range", "foot_below_floor", "limb_in_torso",
               "joint_jump", "any")
QUALITY = ("off_skeleton_frames", *(f"implausible_{name}_frames" for name in IMPLAUSIBLE),
           "rotation_consistency_m", "velocity_consistency_m")


def body_quality(joints: np.ndarray, features: np.ndarray | None = None, prefix: str = "") -> dict[str, float]:
    """`QUALITY` of one motion's joints (N, 22, 3; floor at y = 0) and features (N, 263; None:
    no consistency columns), each name with `prefix`."""
    flags = implausible_frames(joints)
    values: dict[str, float] = {"off_skeleton_frames": int(off_skeleton_frames(joints).sum())}
    values.update({f"implausible_{name}_frames": int(flags[name].sum()) for name in IMPLAUSIBLE})
    if features is not None:
        agreement = feature_consistency(features)
        values["rotation_consistency_m"] = agreement["rotations_m"]
        values["velocity_consistency_m"] = agreement["velocities_m"]
    return {f"{prefix}{name}": value for name, value in values.items()}


def _sample_quality(sample: dict, joints: np.ndarray) -> dict[str, float]:
    """`body_quality` of a samples row's output body and, when it has them, its network joints."""
    frames = sample["num_frames"]
    features = None if sample.get("features") is None else np.asarray(sample["features"], np.float64).reshape(frames, -1)
    values = body_quality(joints, features)
    if sample.get("joints_network") is not None:
        network = np.asarray(sample["joints_network"], dtype=np.float64).reshape(frames, 22, 3)
        values.update(body_quality(network, prefix="network_"))
    return values


def penetration(mesh: trimesh.Trimesh, points: np.ndarray, depth: float = PENETRATION_DEPTH_M) -> tuple[float, float]:
    """(mean depth (m) of the points inside the watertight `mesh`, 0 if none; fraction of frames
    with a point deeper than `depth`) of body points (F, P, 3)."""
    signed = exact_signed_distance(mesh, np.asarray(points))
    inside = signed < 0
    value = float(-signed[inside].mean()) if inside.any() else 0.0
    return value, float(np.mean((signed < -depth).any(axis=-1)))


@lru_cache(maxsize=64)
def watertight_chair(future_dir: str, model_id: str) -> trimesh.Trimesh:
    """The model-space chair `<future_dir>/<model_id>/raw_model.obj`, made watertight."""
    path = Path(future_dir) / model_id / RAW_MODEL_NAME
    return make_watertight(load_obj(path), path)


def interaction_metrics(samples: list[dict], rows: dict[str, dict], future_dir: str) -> pd.DataFrame:
    """Per sample: goal errors against its row's `goal_root`, penetration of its world joints'
    proxy points into its chair (`model_id` placed by `object_to_world`), foot-skating ratio.

    Args:
        samples: rows with `sample_id`, `num_frames`, `root` (N, 5), `joints_world` (N, 22, 3),
            `model_id`, `object_to_world` (4, 4) (ground truth rows of `interactions` work too).
        rows: the SAMP augmentation rows by sample id (for `goal_root`).
        future_dir: the 3D-FUTURE-model folder the build read (manifest `extra.future`).
    """
    proxy = BodyProxy.default()
    out = []
    for sample in samples:
        frames = sample["num_frames"]
        root = np.asarray(sample["root"], dtype=np.float64).reshape(frames, 5)
        joints = np.asarray(sample["joints_world"], dtype=np.float64).reshape(frames, 22, 3)
        goal = np.asarray(rows[sample["sample_id"]]["goal_root"], dtype=np.float64)
        chair = watertight_chair(future_dir, sample["model_id"]).copy()
        chair.apply_transform(np.asarray(sample["object_to_world"], dtype=np.float64).reshape(4, 4))
        value, ratio = penetration(chair, proxy.pose(joints))
        row = dict(zip(INTERACTION_COLUMNS, [sample["sample_id"], frames, *arrival_errors(root, goal), value, ratio,
                                             foot_skating_ratio(joints)]))
        out.append({**row, **_sample_quality(sample, joints)})
    return pd.DataFrame(out)


def lifting_metrics(lifted: list[dict]) -> pd.DataFrame:
    """Per lifted motion: the largest pelvis distance (m) to its trajectory and the foot-skating
    ratio of its canonical joints (HumanML3D's frame, floor at y = 0; the room frame lifts it to
    the room's floor height)."""
    out = []
    for sample in lifted:
        frames = sample["num_frames"]
        joints = np.asarray(sample["joints"], dtype=np.float64).reshape(frames, 22, 3)
        root = np.asarray(sample["root"], dtype=np.float64).reshape(frames, 5)
        out.append({"sample_id": sample["sample_id"], "num_frames": frames,
                    "pelvis_distance_m": float(np.linalg.norm(joints[:, 0] - root[:, :3], axis=-1).max()),
                    "foot_skating_ratio": foot_skating_ratio(joints), **_sample_quality(sample, joints)})
    return pd.DataFrame(out)


def _pooled(per_sample: pd.DataFrame, column: str) -> float:
    """A per-sample ratio pooled over all frames."""
    frames = per_sample["num_frames"]
    return float((per_sample[column] * frames).sum() / max(int(frames.sum()), 1))


def summarise_quality(per_sample: pd.DataFrame) -> dict:
    """The `QUALITY` frame counts as shares of all frames, and the consistencies' means, for each
    prefix present (the output body, and `network_`)."""
    frames = max(int(per_sample["num_frames"].sum()), 1)
    summary = {}
    for column in per_sample.columns:
        name = column.removeprefix("network_")
        if name.endswith("_frames") and name in QUALITY:
            summary[column.replace("_frames", "_ratio")] = float(per_sample[column].sum() / frames)
        elif name in QUALITY:
            summary[column] = float(per_sample[column].mean())
    return summary


def summarise_interactions(per_sample: pd.DataFrame) -> dict:
    """Means of the goal errors and penetration depth; the penetration and foot-skating ratios
    pooled over frames."""
    summary = {"samples": int(len(per_sample)), "frames": int(per_sample["num_frames"].sum())}
    summary.update({f"{name}_m" if name != "orientation_error" else f"{name}_rad": float(per_sample[name].mean())
                    for name in GOAL_ERRORS})
    summary["penetration_m"] = float(per_sample["penetration_m"].mean())
    summary["penetration_ratio"] = _pooled(per_sample, "penetrating_frame")
    summary["foot_skating_ratio"] = _pooled(per_sample, "foot_skating_ratio")
    return {**summary, **summarise_quality(per_sample)}


def summarise_lifting(per_sample: pd.DataFrame) -> dict:
    """The largest and mean pelvis distance to the trajectories; foot skating pooled over frames."""
    return {"samples": int(len(per_sample)), "frames": int(per_sample["num_frames"].sum()),
            "max_pelvis_distance_m": float(per_sample["pelvis_distance_m"].max()),
            "mean_pelvis_distance_m": float(per_sample["pelvis_distance_m"].mean()),
            "foot_skating_ratio": _pooled(per_sample, "foot_skating_ratio"), **summarise_quality(per_sample)}
