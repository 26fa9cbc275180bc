"""Lifting root trajectories to whole bodies (paper §3.3, PriorMDM's role): the full-body base
in-paints the body around a given pelvis trajectory.

The known values are the trajectory's 5 root values and the 4 root channels of the 263-d
features derived from it (`root_channels`). In-painting "impose" (the paper's) imposes them at
every denoising step, so the lifted features agree with the trajectory; the joints are recovered
with the imposed absolute root (`model.body.joints.interaction_to_joints`), so the pelvis is the
trajectory itself. "guide" (OmniControl's, the paper's Table 4) imposes nothing: the network reads
them as its condition and a trajectory objective pulls the pelvis towards them
(`model.body.trajectory_guidance`); the pelvis is then the body's own (`root_of_body`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contract.dataset import open_dataset
from contract.parquet import read_table_file, write_table_file
from contract.tables import BODY_SAMPLES, LOCO3DFRONT, NAV_SAMPLES
from model.body.joints import LIFTING_DIMS
from model.body.sampling import BodyRequest, BodySampleConfig, GuidanceTerms, generate_bodies
from model.body.trajectory_guidance import InpaintingConfig, generate_guided_bodies
from model.core.checkpoint import TrainedModel
from model.core.data import Progress
from model.core.text import TextEncoder, build_text_encoder
from motion.features import ROOT_LIN_VEL, ROOT_ROT_VEL, ROOT_Y, facing_heading, recover_root
from motion.geometry import rotate_about_y, transform_points, wrap_to_pi
from motion.root import INTERACTION_DIM, ROOT_DIM, root_to_heading, split_interaction_vector


def root_channels(root: np.ndarray) -> np.ndarray:
    """(N, 4) HumanML3D root channels `[rot_vel, lin_vel_x, lin_vel_z, root_y]` of a root
    trajectory (N >= 2, 5) `[x, y, z, cos θ, sin θ]`, the inverse of `motion.features.recover_root`:
    frame i's velocities step from frame i to i + 1 (rotation velocity is minus half the heading
    step; linear velocity is the xz step in the heading frame of frame i + 1). The last frame
    has no next one: it repeats the velocities of the frame before."""
    root = np.asarray(root, dtype=np.float64)
    if root.ndim != 2 or root.shape[1] != ROOT_DIM or len(root) < 2:
        raise ValueError(f"a root trajectory needs shape (N >= 2, {ROOT_DIM}), got {root.shape}")
    heading = root_to_heading(root)
    rot_vel = -0.5 * wrap_to_pi(np.diff(heading))
    step = np.zeros((len(root) - 1, 3))
    step[:, [0, 2]] = np.diff(root[:, [0, 2]], axis=0)
    lin_vel = rotate_about_y(step, -heading[1:])[:, [0, 2]]
    velocities = np.concatenate([rot_vel[:, None], lin_vel], axis=1)
    velocities = np.concatenate([velocities, velocities[-1:]], axis=0)
    return np.concatenate([velocities, root[:, 1:2]], axis=1)


def lifting_known(root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(known, mask), each (N, 268) float32, of lifting a root trajectory (N, 5)."""
    root = np.asarray(root, dtype=np.float32)
    known = np.zeros((len(root), INTERACTION_DIM), dtype=np.float32)
    known[:, :3], known[:, 3], known[:, 4] = root[:, :3], root[:, 4], root[:, 3]
    channels = root_channels(root)
    for index, piece in ((ROOT_ROT_VEL, channels[:, 0:1]), (ROOT_LIN_VEL, channels[:, 1:3]), (ROOT_Y, channels[:, 3:4])):
        known[:, ROOT_DIM + index.start: ROOT_DIM + index.stop] = piece
    mask = np.zeros_like(known)
    mask[:, :LIFTING_DIMS] = 1.0
    return known, mask


def lifting_request(sample_id: str, text: str, root: np.ndarray, start: np.ndarray | None = None) -> BodyRequest:
    """The request of lifting a root trajectory (N, 5); with `start` (263-d features, e.g. the
    last frame of a motion the walk continues) the first frame's pose (its root channels stay the
    trajectory's) is faded in (`BodyRequest.faded`): the body-base never saw a known pose beside
    a lifting path, and imposed it continued from its own first frame instead (a foot 0.63 m
    from the first frame to the second)."""
    known, mask = lifting_known(root)
    faded = None
    if start is not None:
        known[0, LIFTING_DIMS:] = np.asarray(start, np.float32)[LIFTING_DIMS - ROOT_DIM:]
        faded = np.zeros_like(mask)
        faded[0, LIFTING_DIMS:] = 1.0
    return BodyRequest(sample_id, text, known, mask, faded=faded)


@dataclass
class LiftedMotion:
    """One lifted motion in its canonical frame: the body's features, joints and own root (its
    pelvis and the heading its features turn by), beside the trajectory it was given."""

    sample_id: str
    text: str
    features: np.ndarray  # (N, 263)
    root: np.ndarray  # (N, 5), the given trajectory
    joints: np.ndarray  # (N, 22, 3)
    network_joints: np.ndarray  # (N, 22, 3), before the skeleton (`model.body.skeleton`)
    body_root: np.ndarray  # (N, 5) navigation layout


def lift(trained: TrainedModel, sample_ids: Sequence[str], texts: Sequence[str], roots: Sequence[np.ndarray],
         cfg: BodySampleConfig, text_encoder: TextEncoder, progress: Progress | None = None,
         guidance: GuidanceTerms | None = None, inpainting: InpaintingConfig | None = None,
         starts: Sequence[np.ndarray | None] | None = None) -> list[LiftedMotion]:
    """Whole bodies along each root trajectory (N_i, 5), from the body-base checkpoint `trained`,
    optionally under test-time guidance of the pose (e.g. J_p against the furniture beside the
    walk); `inpainting` (default: impose) says how the pelvis follows the trajectory; `starts`:
    each motion's known first pose (263-d features, None: free)."""
    if trained.config.stage != "body-base":
        raise ValueError(f"lifting needs a body-base checkpoint, got {trained.config.stage}")
    inpainting = inpainting or InpaintingConfig()
    starts = starts if starts is not None else [None] * len(roots)
    requests = [lifting_request(sid, text, root, start) for sid, text, root, start in zip(sample_ids, texts, roots, starts)]
    if inpainting.inpainting == "impose":
        bodies = generate_bodies(trained, requests, cfg, text_encoder, guidance, progress)
    elif inpainting.inpainting == "guide":
        bodies = generate_guided_bodies(trained, requests, cfg, text_encoder, inpainting.trajectory_weight, guidance,
                                        inpainting.path_condition, progress)
    else:
        raise ValueError(f"unknown in-painting {inpainting.inpainting!r} (impose or guide)")
    return [LiftedMotion(body.sample_id, body.text, body.vectors[:, ROOT_DIM:], np.asarray(root, np.float32), body.joints,
                         body.network_joints, split_interaction_vector(body.vectors)[0])
            for body, root in zip(bodies, roots)]


def root_of_body(features: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(N, 5) navigation root `[x, y, z, cos θ, sin θ]` of a lifted body's own pelvis: its joints'
    pelvis (N, 22, 3) and the heading its features (N, 263) turn by from its first frame's facing
    (the heading of the vectors `model.body.skeleton.body_vectors` gives it)."""
    heading = facing_heading(np.asarray(joints[0], np.float64)) + recover_root(np.asarray(features, np.float64))[0]
    return np.concatenate([np.asarray(joints, np.float64)[:, 0], np.cos(heading)[:, None], np.sin(heading)[:, None]],
                          axis=1).astype(np.float32)


def lift_to_parquet(trained: TrainedModel, trajectories: Path, dataset: Path, out: Path, cfg: BodySampleConfig,
                    text_encoder: TextEncoder | None = None, progress: Progress | None = None,
                    inpainting: InpaintingConfig | None = None, pelvis_out: Path | None = None) -> Path:
    """Lift with the body-base `trained` the root trajectories of a navigation samples file
    (`model.nav_samples`) of the pairs of the Loco-3D-FRONT folder `dataset` (`inpainting`:
    default impose); write `model.body_samples` to `out` (Parquet; `root` is the given
    trajectory, `root_of_body` of its features and joints the body's own), with the joints also
    in each pair's room frame; with `pelvis_out`, also the bodies' own pelvis trajectories as
    `model.nav_samples` there (`root` and `root_predicted` alike: nothing is imposed after the
    network), which the navigation metrics score (`model.nav.metrics`)."""
    table = read_table_file(Path(trajectories), NAV_SAMPLES)
    rows = table.to_pylist()
    pairs = open_dataset(dataset, LOCO3DFRONT).table("pairs", columns=["sample_id", "canonical_to_world"])
    to_world = dict(zip(pairs.column("sample_id").to_pylist(), pairs.column("canonical_to_world").to_pylist()))
    unknown = [row["sample_id"] for row in rows if row["sample_id"] not in to_world]
    if unknown:
        raise ValueError(f"{trajectories}: {len(unknown)} samples are no pairs of {dataset}, e.g. {unknown[0]!r}")
    encoder = text_encoder or build_text_encoder(trained.config.text_encoder)
    lifted = lift(trained, [r["sample_id"] for r in rows], [r["text"] for r in rows],
                  [NAV_SAMPLES.array(r, "root") for r in rows], cfg, encoder, progress, inpainting=inpainting)
    write_table_file(Path(out), [{
        "sample_id": m.sample_id, "text": m.text, "num_frames": len(m.root), "features": m.features, "root": m.root,
        "joints": m.joints,
        "joints_world": transform_points(np.asarray(to_world[m.sample_id]).reshape(4, 4), m.joints).astype(np.float32),
        "joints_network": m.network_joints,
    } for m in lifted], BODY_SAMPLES)
    if pelvis_out is not None:
        write_table_file(Path(pelvis_out), [{
            "sample_id": m.sample_id, "text": m.text, "num_frames": len(m.root), "root": own, "root_predicted": own,
        } for m, own in ((m, root_of_body(m.features, m.joints)) for m in lifted)], NAV_SAMPLES)
    return Path(out)
