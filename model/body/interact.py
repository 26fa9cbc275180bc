"""Generating the interaction of a SAMP augmentation row (paper §3.4): from its start pose and
goal pelvis, with its own chair for the object branch."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import trimesh

from contract.dataset import open_dataset
from contract.parquet import write_table_file
from contract.tables import INTERACTION_SAMPLES, INTERACTIONS, SAMPAUG
from model.body.guidance import feet_on_floor_objective, interaction_goal_objective, penetration_objective
from model.body.joints import MASK_KINDS, known_masks
from model.body.metrics import watertight_chair
from model.body.sampling import BodyRequest, BodySampleConfig, GuidanceTerms, generate_bodies
from model.core.checkpoint import TrainedModel
from model.core.data import Progress
from model.core.guidance import GuidanceTerm
from model.core.text import TextEncoder, build_text_encoder
from motion.geometry import transform_points
from motion.root import INTERACTION_DIM, ROOT_DIM
from sampaug.sdf import MeshSDFBatch

COLUMNS = ["sample_id", "texts", "num_frames", "start_interaction", "goal_root", "bps_object", "bps_center",
           "canonical_to_world", "model_id", "object_to_world"]
BODY_STAGES = ("body-base", "body-object")
# Depth (m) J_p's guidance tolerates: the seat contact of the SAMP takes' own poses.
PENETRATION_MARGIN = 0.01


def interaction_request(row: dict, basis_points: int | None) -> BodyRequest:
    """The known values of a row: every value of its first frame and the pelvis root
    `[x, y, z, sin θ, cos θ]` of its last; with `basis_points`, its chair's first BPS distances."""
    frames = row["num_frames"]
    known = np.zeros((frames, INTERACTION_DIM), dtype=np.float32)
    known[0] = INTERACTIONS.array(row, "start_interaction")
    goal = INTERACTIONS.array(row, "goal_root")
    known[-1, :ROOT_DIM] = [goal[0], goal[1], goal[2], goal[4], goal[3]]
    kind = torch.tensor([MASK_KINDS.index("interaction")])
    mask = known_masks(kind, torch.tensor([frames]), frames)[0].numpy()
    extra = {}
    if basis_points is not None:
        extra = {"bps_object": np.asarray(row["bps_object"][:basis_points], np.float32),
                 "bps_center": INTERACTIONS.array(row, "bps_center").astype(np.float32)}
    return BodyRequest(row["sample_id"], row["texts"][0], known, mask, extra)


def interaction_guidance(rows: list[dict], goal_weight: float, penetration_weight: float,
                         chairs: dict[str, trimesh.Trimesh], feet_weight: float = 0.0,
                         feet_frames: int = 10) -> GuidanceTerms:
    """Test-time guidance of the rows' interactions: J_g towards each row's goal pelvis (through
    the denoiser) and J_p, the depth beyond `PENETRATION_MARGIN` in its chair (`chairs`:
    watertight world-placed meshes by sample id, queried exactly), as a step on the predicted x0
    itself (`model.core.guidance.GuidanceTerm`); with `feet_weight`, the feet brought down onto
    the canonical floor over the last `feet_frames` frames the same way (`feet_on_floor_objective`)."""
    by_id = {row["sample_id"]: row for row in rows}

    def terms(chunk: list[BodyRequest], num_frames: int) -> list:
        lengths = torch.tensor([len(r.known) for r in chunk])
        goal = torch.stack([torch.from_numpy(r.known[-1, :ROOT_DIM]) for r in chunk])
        valid = torch.arange(num_frames)[None] < lengths[:, None]
        used = [GuidanceTerm(goal_weight, interaction_goal_objective(goal, lengths))]
        if penetration_weight > 0:
            to_world = torch.stack([torch.from_numpy(INTERACTIONS.array(by_id[r.sample_id], "canonical_to_world")
                                                     .astype(np.float32)) for r in chunk])
            sdf = MeshSDFBatch.from_meshes([chairs[r.sample_id] for r in chunk])
            objective = penetration_objective(sdf, to_world, valid, margin=PENETRATION_MARGIN)
            used.append(GuidanceTerm(penetration_weight, objective, through_network=False))
        if feet_weight > 0:
            used.append(GuidanceTerm(feet_weight, feet_on_floor_objective(lengths, feet_frames), through_network=False))
        return used

    return terms


def placed_chairs(rows: list[dict], future_dir: str) -> dict[str, trimesh.Trimesh]:
    """The watertight chair of each row, placed in its world (`object_to_world`)."""
    return {row["sample_id"]: watertight_chair(future_dir, row["model_id"]).copy().apply_transform(
        INTERACTIONS.array(row, "object_to_world")) for row in rows}


def sample_interactions(trained: TrainedModel, rows: list[dict], cfg: BodySampleConfig,
                        text_encoder: TextEncoder, guidance: GuidanceTerms | None = None,
                        progress: Progress | None = None) -> list[dict]:
    """`model.interaction_samples` rows answering the SAMP augmentation `rows`, optionally with
    test-time guidance (`interaction_guidance`)."""
    stage = trained.config.stage
    if stage not in BODY_STAGES:
        raise ValueError(f"interactions need a body-base or body-object checkpoint, got {stage}")
    basis_points = trained.config.object.basis_points if stage == "body-object" else None
    bodies = generate_bodies(trained, [interaction_request(r, basis_points) for r in rows], cfg, text_encoder, guidance,
                             progress)
    samples = []
    for body, row in zip(bodies, rows):
        vectors = body.vectors
        root = np.concatenate([vectors[:, :3], vectors[:, 4:5], vectors[:, 3:4]], axis=1)
        to_world = INTERACTIONS.array(row, "canonical_to_world")
        samples.append({
            "sample_id": body.sample_id, "text": body.text, "num_frames": len(vectors),
            "features": vectors[:, ROOT_DIM:], "root": root, "joints": body.joints,
            "joints_world": transform_points(to_world, body.joints).astype(np.float32),
            "model_id": row["model_id"], "object_to_world": INTERACTIONS.array(row, "object_to_world"),
            "joints_network": body.network_joints,
        })
    return samples


def interactions_to_parquet(trained: TrainedModel, dataset: Path, split: str, out: Path, cfg: BodySampleConfig,
                            limit: int | None = None, text_encoder: TextEncoder | None = None,
                            goal_weight: float = 0.0, penetration_weight: float = 0.0,
                            progress: Progress | None = None) -> Path:
    """Generate with `trained` (a full-body stage) the interactions of the rows of `split` of the
    SAMP augmentation folder `dataset` (the first `limit` in shard order) and write
    `model.interaction_samples` to `out`; positive weights switch on the test-time guidance
    terms J_g and J_p."""
    source = open_dataset(dataset, SAMPAUG)
    rows = source.table("interactions", split, columns=COLUMNS).to_pylist()[:limit]
    encoder = text_encoder or build_text_encoder(trained.config.text_encoder)
    guidance = None
    if goal_weight > 0 or penetration_weight > 0:
        chairs = placed_chairs(rows, str(source.source_folder("future"))) if penetration_weight > 0 else {}
        guidance = interaction_guidance(rows, goal_weight, penetration_weight, chairs)
    write_table_file(Path(out), sample_interactions(trained, rows, cfg, encoder, guidance, progress), INTERACTION_SAMPLES)
    return Path(out)
