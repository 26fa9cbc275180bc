"""What each training stage reads and builds: its data, conditions and model.

The trainer (`model.stages.train`) is the same for every stage; a `StageData` tells it what one stage
trains on. Navigation stages (`nav-base`, `nav-scene`) read Loco-3D-FRONT pairs and model the
5-d root; the full-body base (`body-base`) reads the motions of both datasets and models the
268-d interaction vector under drawn conditioning masks (`model.body.joints.MASK_KINDS`);
`nav-body` (Table 4's full-body representation, `model.stages.nav_body`) models the pairs' whole
bodies in their rooms with nav-scene's floor-map branch on the frozen body-base.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.data import Dataset

from contract.dataset import dataset_dir
from contract.tables import LOCO3DFRONT, SAMPAUG
from model.body.data import BodyMotionDataset, ObjectInteractionDataset, body_collate, object_collate
from model.body.guidance import chair_sdf, penetration_objective
from model.body.joints import (
    MASK_KINDS,
    body_condition,
    bone_length_loss,
    draw_kinds,
    foot_contact_loss,
    joint_position_loss,
    joint_velocity_loss,
    pose_range_loss,
    rotation_position_loss,
)
from model.body.metrics import watertight_chair
from model.body.object_branch import ObjectDenoiser
from model.core.config import RunConfig
from model.core.denoiser import build_denoiser
from model.core.diffusion import X0Penalty
from model.nav.data import NavPairDataset, collate
from model.nav.network import build_nav_model, nav_condition, uses_floor_map
from model.nav.scene import ControlNetDenoiser, floor_penetration
from model.stages.nav_body import NAV_BODY, NavBodyDataset, nav_body_collate, nav_body_condition
from motion.root import INTERACTION_DIM, ROOT_DIM

NAV_STAGES = ("nav-base", "nav-scene")
BODY_STAGES = ("body-base", "body-object")
# The stage whose frozen weights a ControlNet-style stage starts from.
BASE_STAGES = {"nav-scene": "nav-base", "body-object": "body-base", NAV_BODY: "body-base"}
# The object branch's penetration penalty reads every 4th frame: the posed body points of all
# frames cost more than the rest of the training step, and a seated body barely moves in 4 frames.
PENETRATION_STRIDE = 4
FEATURE_DIMS = {**{s: ROOT_DIM for s in NAV_STAGES}, **{s: INTERACTION_DIM for s in (*BODY_STAGES, NAV_BODY)}}

Penalty = Callable[[torch.Tensor], torch.Tensor]


@dataclass(frozen=True)
class PenaltyTerm:
    """A training penalty of a stage: its loss term's name, its weight, and batch -> an
    objective of the predicted (normalised) x0: a scalar, or per-sample costs when
    `signal_weighted` (`model.core.diffusion.X0Penalty`)."""

    name: str
    weight: float
    build: Callable[[dict], Penalty]
    signal_weighted: bool = False

    def bind(self, batch: dict) -> X0Penalty:
        """The term's training-loss penalty on `batch`."""
        return X0Penalty(self.name, self.weight, self.build(batch), self.signal_weighted)


def _used(*terms: PenaltyTerm | None) -> list[PenaltyTerm]:
    return [term for term in terms if term is not None and term.weight > 0]


@dataclass
class StageData:
    """One stage's training data.

    Args:
        dataset: items addressed by `(index, epoch)`.
        lengths: frames per item (for length-bucketed batches).
        collate: items -> batch.
        x0_key: the batch entry the diffusion models (normalised).
        mean, std: its normalisation, saved with the checkpoint.
        condition: (batch, text embeddings, generator) -> condition dict.
        penalties: the training penalties with a positive weight (the floor "collision", the
            body's "foot_contact", the object branch's chair "penetration").
        channel_weight: (D,) MSE weight of each channel, or None (all 1).
        basis: the BPS points an object branch reads, or None.
    """

    dataset: Dataset
    lengths: np.ndarray
    collate: Callable[[list[dict]], dict]
    x0_key: str
    mean: torch.Tensor
    std: torch.Tensor
    condition: Callable[[dict, torch.Tensor, torch.Generator], dict]
    penalties: list[PenaltyTerm]
    basis: torch.Tensor | None = None
    channel_weight: torch.Tensor | None = None


def check_stage(cfg: RunConfig) -> None:
    """ValueError when `cfg.denoiser.feature_dim` is not the stage's."""
    if cfg.stage not in FEATURE_DIMS:
        raise ValueError(f"unknown stage {cfg.stage!r} (expected one of {sorted(FEATURE_DIMS)})")
    if cfg.denoiser.feature_dim != FEATURE_DIMS[cfg.stage]:
        raise ValueError(f"stage {cfg.stage} models {FEATURE_DIMS[cfg.stage]}-d frames, the config says "
                         f"denoiser.feature_dim {cfg.denoiser.feature_dim} (use model.core.config.with_stage)")


def needs_base_checkpoint(cfg: RunConfig) -> bool:
    """Whether training `cfg` starts from a trained base (`BASE_STAGES`): ControlNet
    fine-tuning of nav-scene and nav-body, and the object branch."""
    if cfg.stage in ("nav-scene", NAV_BODY):
        return cfg.scene.branch == "controlnet" and not cfg.scene.one_stage
    return cfg.stage in BASE_STAGES


Stats = tuple[torch.Tensor, torch.Tensor]


def _nav_data(cfg: RunConfig, data: Path, device: torch.device, stats: Stats | None) -> StageData:
    scene = uses_floor_map(cfg)
    weight = cfg.train.collision_weight if scene else 0.0
    dataset = NavPairDataset(dataset_dir(data, LOCO3DFRONT), "train", cfg.floor_crop if scene else None,
                             cfg.denoiser.max_frames, cfg.train.seed, stats, floor_distance=weight > 0)
    mean, std = dataset.mean.to(device), dataset.std.to(device)

    def penalty(batch: dict) -> Penalty:
        return lambda x0: floor_penetration(batch["floor_distance"], x0 * std + mean, batch["valid"], cfg.floor_crop)

    return StageData(dataset, dataset.pairs.lengths, collate, "root", dataset.mean, dataset.std,
                     lambda batch, text, generator: nav_condition(batch, text), _used(PenaltyTerm("collision", weight, penalty)))


def _body_data(cfg: RunConfig, data: Path, device: torch.device, stats: Stats | None) -> StageData:
    if cfg.stage == "body-object":
        return _object_data(cfg, data, device, stats)
    dataset = BodyMotionDataset(dataset_dir(data, LOCO3DFRONT), dataset_dir(data, SAMPAUG), "train",
                                cfg.denoiser.max_frames, cfg.train.seed, stats)
    weights = cfg.train.mask_weights

    def condition(batch: dict, text: torch.Tensor, generator: torch.Generator) -> dict:
        kinds = draw_kinds(len(batch["texts"]), weights, generator, batch["motion"].device)
        return body_condition(batch, text, kinds)

    return StageData(dataset, dataset.lengths, body_collate, "motion", dataset.mean, dataset.std, condition,
                     _body_losses(cfg, dataset.mean, dataset.std), channel_weight=_root_weight(cfg))


def _nav_body_data(cfg: RunConfig, data: Path, device: torch.device, stats: Stats | None) -> StageData:
    """The pairs' whole bodies in their rooms, normalised as the frozen body-base was, with the
    body stages' losses and the floor collision J_c of the pelvis."""
    weight = cfg.train.collision_weight
    dataset = NavBodyDataset(dataset_dir(data, LOCO3DFRONT), "train", cfg.floor_crop, cfg.denoiser.max_frames,
                             cfg.train.seed, stats, floor_distance=weight > 0)
    mean, std = dataset.mean.to(device), dataset.std.to(device)

    def penalty(batch: dict) -> Penalty:
        # The interaction vector's pelvis xz are channels 0 and 2, as the root's.
        return lambda x0: floor_penetration(batch["floor_distance"], x0 * std + mean, batch["valid"], cfg.floor_crop)

    return StageData(dataset, dataset.lengths, nav_body_collate, "motion", dataset.mean, dataset.std,
                     lambda batch, text, generator: nav_body_condition(batch, text),
                     _body_losses(cfg, dataset.mean, dataset.std) + _used(PenaltyTerm("collision", weight, penalty)),
                     channel_weight=_root_weight(cfg))


def _object_data(cfg: RunConfig, data: Path, device: torch.device, stats: Stats | None) -> StageData:
    """The interaction segments with their chairs, normalised as the frozen base was."""
    dataset = ObjectInteractionDataset(dataset_dir(data, SAMPAUG), "train", cfg.object.basis_points,
                                       cfg.denoiser.max_frames, cfg.train.seed, stats)
    interaction = MASK_KINDS.index("interaction")

    def condition(batch: dict, text: torch.Tensor, generator: torch.Generator) -> dict:
        kinds = torch.full((len(batch["texts"]),), interaction, device=batch["motion"].device)
        return {**body_condition(batch, text, kinds), "bps_object": batch["bps_object"],
                "bps_center": batch["bps_center"]}

    return StageData(dataset, dataset.lengths, object_collate, "motion", dataset.mean, dataset.std, condition,
                     _body_losses(cfg, dataset.mean, dataset.std) + _used(_chair_penetration(cfg, dataset, device)),
                     basis=torch.from_numpy(dataset.basis), channel_weight=_root_weight(cfg))


def _root_weight(cfg: RunConfig) -> torch.Tensor:
    """(268,) channel weights of the body stages: `root_weight` on the absolute root."""
    weight = torch.ones(INTERACTION_DIM)
    weight[:ROOT_DIM] = cfg.train.root_weight
    return weight


def _body_losses(cfg: RunConfig, mean: torch.Tensor, std: torch.Tensor) -> list[PenaltyTerm]:
    """The body stages' losses on the joints of the predicted x0 (in metres, against the ground
    truth's): MDM's foot contact, position and velocity, the bone lengths, the positions
    through the rotations, and the pose's human range."""

    def term(name: str, weight: float, loss: Callable) -> PenaltyTerm:
        def penalty(batch: dict) -> Penalty:
            scale, shift = std.to(batch["motion"].device), mean.to(batch["motion"].device)
            target = batch["motion"] * scale + shift
            return lambda x0: loss(x0 * scale + shift, target, batch["valid"])

        return PenaltyTerm(name, weight, penalty)

    tc = cfg.train
    return _used(term("foot_contact", tc.foot_contact_weight, foot_contact_loss),
                 term("joint_position", tc.joint_position_weight, joint_position_loss),
                 term("joint_velocity", tc.joint_velocity_weight, joint_velocity_loss),
                 term("bone_length", tc.bone_length_weight, bone_length_loss),
                 term("rotation_position", tc.rotation_position_weight, rotation_position_loss),
                 term("pose_range", tc.pose_range_weight, pose_range_loss))


def _chair_penetration(cfg: RunConfig, dataset: ObjectInteractionDataset, device: torch.device) -> PenaltyTerm | None:
    """The object branch's chair penetration J_p of the predicted x0, per sample and weighted by
    the signal share abar_t, against SDF grids of the training chairs built here, once (None
    without a weight)."""
    tc = cfg.train
    if tc.penetration_weight <= 0:
        return None
    meshes = [watertight_chair(str(dataset.future), m) for m in dataset.model_ids]
    grids = chair_sdf(meshes, tc.penetration_grid, padding=0.1).to(device)
    scale, shift = dataset.std.to(device), dataset.mean.to(device)

    def penalty(batch: dict) -> Penalty:
        objective = penetration_objective(grids.subset(batch["chair_index"].tolist()), batch["canonical_to_chair"],
                                          batch["valid"][:, ::PENETRATION_STRIDE], batch["chair_scale"],
                                          tc.penetration_margin)
        return lambda x0: objective((x0 * scale + shift)[:, ::PENETRATION_STRIDE])

    return PenaltyTerm("penetration", tc.penetration_weight, penalty, signal_weighted=True)


def stage_datasets(stage: str) -> tuple[str, ...]:
    """The datasets (under the data root) a stage trains on."""
    if stage in (*NAV_STAGES, NAV_BODY):
        return (LOCO3DFRONT,)
    return (SAMPAUG,) if stage == "body-object" else (LOCO3DFRONT, SAMPAUG)


def stage_data(cfg: RunConfig, data: Path, device: torch.device | str = "cpu", stats: Stats | None = None) -> StageData:
    """The training data of `cfg.stage` under the data root `data`, normalised with `stats`
    (the frozen base's, or a resumed run's) or else the data's own."""
    check_stage(cfg)
    build = _nav_data if cfg.stage in NAV_STAGES else _nav_body_data if cfg.stage == NAV_BODY else _body_data
    return build(cfg, Path(data), torch.device(device), stats)


def build_model(cfg: RunConfig, mean: torch.Tensor, std: torch.Tensor, base_state: dict | None = None,
                basis: torch.Tensor | None = None) -> nn.Module:
    """The denoiser of `cfg.stage` (see `model.nav.network.build_nav_model` for the navigation stages);
    the object branch keeps `basis` (default zeros, for a checkpoint's buffer to fill)."""
    check_stage(cfg)
    if cfg.stage in NAV_STAGES:
        return build_nav_model(cfg, mean, std, base_state)
    if cfg.stage == "body-base":
        return build_denoiser(cfg)
    base = build_denoiser(cfg)
    if base_state is not None:
        base.load_state_dict(base_state)
    if cfg.stage == NAV_BODY:
        # nav-scene's branch on the body: the map features at each frame's noisy pelvis.
        base.requires_grad_(cfg.scene.one_stage)
        return ControlNetDenoiser(base, cfg.scene, cfg.floor_crop, mean, std)
    base.requires_grad_(False)
    basis = torch.zeros(cfg.object.basis_points, 3) if basis is None else basis
    return ObjectDenoiser(base, cfg.object, basis, mean, std)
