"""Dataclass configs for the model package, presets, and their JSON round trip."""

from __future__ import annotations

import dataclasses
import json
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from contract.atomic import atomic_write_json

SceneBranch = Literal["none", "controlnet", "single"]
# Stiffness of the foot planting when lifting (`model.body.foot_planting`): on 32 nav-scene test
# samples lifted by the `small` body-base, 300 left 18% of the frames skating, 1000 5%.
LIFT_FOOT_PLANTING = 1000.0
Stage = Literal["nav-base", "nav-scene", "body-base", "body-object", "nav-body"]
# `small`'s steps of nav-body (Table 4's full-body representation, not trained by `make train`):
# about 10 minutes on 2 cores (a step cost 1.8 body-base steps on one thread of a loaded machine,
# and `make train` runs body-base at 0.37 s per step).
NAV_BODY_STEPS = 800


@dataclass
class DenoiserConfig:
    """Transformer denoiser over frames (MDM-style: timestep and text tokens prepended).

    Args:
        feature_dim: per-frame motion features (5 for the navigation root).
        latent_dim, num_layers, num_heads, ff_dim, dropout: transformer encoder sizes.
        text_dim: text embedding size given by the text encoder.
        max_frames: longest sequence (positional encoding length).
        text_drop_prob: probability a sample's text is replaced by the null embedding in training.
        known_relative: frames encoded relative to the known (imposed) frames: the interpolation
            of the known values and the gaps to the previous and next known frame are inputs,
            the positional encoding is that of the gaps, and the head predicts the offset from
            the interpolation (see `model.core.denoiser.MotionEmbedding`). False is MDM's absolute
            frame index and x0 head.
        frames_per_token: consecutive frames one transformer token stands for. Above 1 the
            frames of a token are concatenated into its input, and the head predicts one value
            per token, linearly interpolated between token centres to every frame: the predicted
            x0 is smooth by construction (a per-frame head leaves a frame-to-frame jitter that the
            x0 MSE barely penalises), and the transformer runs on that many times fewer tokens.
            1 is MDM's one token per frame.
        token_interpolation: how token values become frames when frames_per_token > 1: "linear"
            between token centres, or "cubic" (B-spline control points: continuous acceleration).
        min_period: shortest period, in frames, of the frames' positional encoding (0: all of
            them): shorter sinusoids are left out, since a briefly trained network passes their
            pseudo-random variation from frame to frame straight into x0 as jitter.
        xt_skip: the head predicts a correction to the noisy input instead of x0 itself (EDM's
            preconditioning for unit-variance data, which in the VP process is v-prediction):
            x0 = a + sqrt(abar_t) * P((1 - m) * (x_t - sqrt(abar_t) * a)) + sqrt(1 - abar_t) * head,
            with a the known-value anchor (0 without `known_relative`), m the known mask and P the
            mean over each token's frames (the space the head predicts in). At low noise x0 then
            follows x_t, so the last denoising steps keep what x_t has decided (a gait's phase),
            where a plain x0 head of a briefly trained network returns the mean over what the
            condition allows (feet gliding with the pelvis). Off in both presets: on the `small`
            body stages it made test-time corrections carry from step to step, but the
            interactions started with a jump from their imposed first frame and diverged under
            goal guidance (docs/results.md).
    """

    feature_dim: int = 5
    latent_dim: int = 512
    num_layers: int = 8
    num_heads: int = 4
    ff_dim: int = 1024
    dropout: float = 0.1
    text_dim: int = 384
    max_frames: int = 196
    text_drop_prob: float = 0.1
    known_relative: bool = False
    frames_per_token: int = 1
    token_interpolation: Literal["linear", "cubic"] = "linear"
    min_period: float = 0.0
    xt_skip: bool = False


@dataclass
class FloorCropConfig:
    """Square floor-map crop in the canonical motion frame.

    Args:
        size: crop side in pixels.
        resolution: metres per pixel.
        center_x, center_z: canonical xz (metres) of the crop centre (default: the origin, i.e.
            the first frame's pelvis).
        interpolation: "bilinear" or "nearest" resampling of the room's walkable map.
    """

    size: int = 256
    resolution: float = 0.05
    center_x: float = 0.0
    center_z: float = 0.0
    interpolation: Literal["bilinear", "nearest"] = "bilinear"

    @property
    def extent(self) -> float:
        """Half the crop side in metres."""
        return 0.5 * self.size * self.resolution


@dataclass
class SceneConfig:
    """Scene branch.

    Args:
        branch: "none" (base only), "controlnet" (trainable copy + zero linears into the frozen
            base), "single" (TRACE-style: map features concatenated to one network's frame inputs).
        map_channels: channels of the decoded floor-map feature grid.
        map_stride: the feature grid is 1/map_stride of the crop resolution (4, 8, 16 or 32).
        map_encoder_width: first-stage channels of the ResNet-18 map encoder (64 = original).
        one_stage: train branch and base together from scratch (no frozen base checkpoint).
    """

    branch: SceneBranch = "none"
    map_channels: int = 32
    map_stride: int = 4
    map_encoder_width: int = 64
    one_stage: bool = False


@dataclass
class ObjectConfig:
    """Object-aware branch of the full body (paper §3.4).

    Args:
        basis_points: how many points of the dataset's BPS basis the branch reads (the first
            ones; the paper's 1024 is the whole basis). Both the chair's distances B_O and the
            body's B^n (each point's distance to the nearest joint of a frame) use them.
        hidden_dim: width of the MLP that turns [B^n ; B_O] into the branch's frame signal.
    """

    basis_points: int = 1024
    hidden_dim: int = 256


@dataclass
class DiffusionConfig:
    """Gaussian diffusion (x0 prediction, cosine schedule).

    Args:
        num_steps: training diffusion steps.
        sample_steps: respaced steps used for sampling by default.
        guidance_scale: classifier-free guidance scale s (1 = conditional only).
    """

    num_steps: int = 1000
    sample_steps: int = 100
    guidance_scale: float = 2.5


@dataclass
class TrainConfig:
    """Optimisation.

    Args:
        steps: total optimisation steps.
        batch_size: per-process batch size.
        lr, weight_decay: AdamW.
        lr_schedule: "constant", or "cosine": linear warm-up over `warmup_steps`, then a cosine
            decay to 0 at `steps` (short runs gain much from the annealing).
        warmup_steps: steps of the cosine schedule's linear warm-up.
        ema_decay: EMA of the weights kept for sampling.
        grad_clip: max gradient norm (0 disables).
        log_every, save_every: steps between loss rows / step checkpoints.
        seed: global seed (data order, captions, noise).
        num_workers: DataLoader workers.
        known_weight: loss weight of the imposed start and goal values relative to the other
            frames (the paper pre-trains "emphasizing goal-reaching constraints").
        bucket_batches: sort each window of this many batches by clip length so batches pad
            less (0 = plain shuffling).
        velocity_weight: weight of MDM's velocity loss (MSE of the predicted frame-to-frame
            differences, normalised units) added to the x0 MSE.
        acceleration_weight: weight of the same loss on second differences, which makes the
            frame-to-frame jitter of x0 cost (see `GaussianDiffusion.training_loss`).
        root_weight: body stages: MSE weight of the 5 absolute-root channels relative to the 263
            features; the goal errors are the root's, which at weight 1 is 2% of the loss.
        foot_contact_weight: body stages: weight of MDM's foot-contact loss (mean squared
            velocity, m/frame, of the predicted foot joints at the frames where the ground truth's
            contact labels hold them planted; `model.body.joints.foot_contact_loss`).
        joint_position_weight: body stages: weight of MDM's position loss (mean squared distance,
            m^2, of the predicted x0's joints to the ground truth's; `joint_position_loss`).
        joint_velocity_weight: body stages: weight of MDM's velocity loss on those joints
            (`model.body.joints.joint_velocity_loss`).
        bone_length_weight: body stages: weight of the squared difference (m^2) of the
            predicted bones' lengths to the ground truth body's (`bone_length_loss`).
        rotation_position_weight: body stages: weight of the position loss through the 6-D
            rotations (forward kinematics of them against the ground truth's joints, m^2;
            `model.body.joints.rotation_position_loss`): the rotations then describe the body.
        pose_range_weight: body stages: weight of the plausibility prior on the predicted x0's
            joints (`model.body.joints.pose_range_loss`: thighs beyond the human hip range, rad^2,
            and feet below the floor, m^2; zero on the dataset's bodies).
        collision_weight: weight of the paper's collision objective J_c (mean distance, m, of
            the predicted pelvis off the walkable floor; `model.nav.scene.floor_penetration`) added
            to the loss of stages that read floor maps (the paper applies J_c only as test-time
            guidance; 0 trains on the MSE alone). Ignored by nav-base.
        penetration_weight: body-object: weight of the paper's chair penetration objective J_p
            (`model.body.guidance.penetration_objective`: per frame, the summed depth (m) beyond
            `penetration_margin` of the body-proxy points inside the row's chair, against a
            `penetration_grid`^3 SDF grid of each chair) on the predicted x0 (the paper applies
            J_p only as test-time guidance; 0: off).
        penetration_margin: depth (m) a body point may go into the chair free of cost: the
            ground truth's seated contact sits about 1 cm deep, its thighs once 3 cm.
        penetration_grid: resolution of the training chairs' SDF grids.
        mask_weights: body stages: how often each conditioning of `model.body.joints.MASK_KINDS` is
            drawn for a training sample (interaction, lifting, start, none).
    """

    steps: int = 420_000
    batch_size: int = 64
    lr: float = 1e-4
    weight_decay: float = 0.0
    lr_schedule: Literal["constant", "cosine"] = "constant"
    warmup_steps: int = 0
    ema_decay: float = 0.9999
    grad_clip: float = 1.0
    log_every: int = 100
    save_every: int = 10_000
    seed: int = 0
    num_workers: int = 0
    bucket_batches: int = 0
    known_weight: float = 1.0
    velocity_weight: float = 0.0
    acceleration_weight: float = 0.0
    root_weight: float = 1.0
    foot_contact_weight: float = 0.0
    joint_position_weight: float = 0.0
    joint_velocity_weight: float = 0.0
    bone_length_weight: float = 0.0
    rotation_position_weight: float = 0.0
    pose_range_weight: float = 0.0
    collision_weight: float = 0.0
    penetration_weight: float = 0.0
    penetration_margin: float = 0.01
    penetration_grid: int = 32
    mask_weights: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)


@dataclass
class RunConfig:
    """Everything needed to rebuild and train a model; saved into every checkpoint."""

    stage: Stage = "nav-base"
    denoiser: DenoiserConfig = field(default_factory=DenoiserConfig)
    floor_crop: FloorCropConfig = field(default_factory=FloorCropConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)
    object: ObjectConfig = field(default_factory=ObjectConfig)
    diffusion: DiffusionConfig = field(default_factory=DiffusionConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    text_encoder: str = "minilm"
    base_checkpoint: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        """Inverse of `to_dict`; unknown keys raise so stale configs fail loudly."""
        return _from_dict(cls, data)

    @classmethod
    def read_json(cls, path: Path) -> RunConfig:
        """A config written by `write_json` (ValueError naming the file if it is not one)."""
        try:
            return cls.from_dict(json.loads(Path(path).read_text()))
        except (json.JSONDecodeError, TypeError, ValueError) as error:
            raise ValueError(f"{path}: not a run config ({error})") from None

    def write_json(self, path: Path) -> None:
        """Write the resolved config as indented JSON."""
        atomic_write_json(Path(path), self.to_dict(), indent=2)


def _from_dict(cls: type, data: dict[str, Any]) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(data) - set(fields)
    if unknown:
        raise ValueError(f"unknown {cls.__name__} keys: {sorted(unknown)}")
    kwargs = {}
    for name, value in data.items():
        sub = _NESTED.get((cls, name))
        # JSON has no tuples: lists come back as the tuples the configs hold.
        kwargs[name] = _from_dict(sub, value) if sub is not None else tuple(value) if isinstance(value, list) else value
    return cls(**kwargs)


_NESTED: dict[tuple[type, str], type] = {
    (RunConfig, "denoiser"): DenoiserConfig,
    (RunConfig, "floor_crop"): FloorCropConfig,
    (RunConfig, "scene"): SceneConfig,
    (RunConfig, "object"): ObjectConfig,
    (RunConfig, "diffusion"): DiffusionConfig,
    (RunConfig, "train"): TrainConfig,
}


def _paper(stage: str) -> RunConfig:
    """TeSMo's sizes (paper §4.1), the same for every stage."""
    return RunConfig()


def _small(stage: str) -> RunConfig:
    """Trains on 2 CPU cores in minutes (`make train`).

    Navigation tokens hold 8 frames, the body's 2: a pelvis path is smooth over 0.4 s (with 4,
    the cubic control points' noise left the paths 4.5x as jerky as the ground truth's), while a
    gait's stance and swing are not (fitted with 4-frame tokens at best, the ground truth's
    Loco-3D-FRONT motions skate on 9% of their frames, against 3% with 2 and unfitted). The
    object branch weighs the known start and goal 200 (the base 20): at 20 it ended 0.19 m from
    the goal pelvis, at 200 0.12 m. It trains with the chair penetration J_p at weight 0.03
    (0.1 and 1 pushed the bodies off their goals: 0.16 and 0.21 m). The body stages train with
    MDM's geometric losses on the joints of the predicted features (positions, velocities, bone
    lengths, positions through the 6-D rotations), weighted so that together they are about half
    the feature MSE in the first hundred steps (at 20/100/100/20 they outweighed it), and with the
    pose-range prior (thighs inside the human hip range, feet above the floor: without it the
    lifted bodies' thighs left that range on 9% of the frames, the ground truth's never). Drawing
    the lifting condition twice as often (mask weights 1, 2, 1, 1) left the lifted bodies' FID
    along the ground-truth paths where it was (0.300 against 0.292) and moved the guided
    interactions off their goals (0.143 m against 0.104): each kind is drawn alike.
    """
    navigation = stage in ("nav-base", "nav-scene")  # nav-body's frames are bodies
    return RunConfig(
        denoiser=DenoiserConfig(latent_dim=128, num_layers=4, num_heads=4, ff_dim=256, dropout=0.0,
                                known_relative=True, frames_per_token=8 if navigation else 2,
                                token_interpolation="cubic", min_period=16.0),
        floor_crop=FloorCropConfig(size=128, resolution=0.1),
        scene=SceneConfig(map_channels=16, map_stride=8, map_encoder_width=16),
        object=ObjectConfig(basis_points=256, hidden_dim=128),
        diffusion=DiffusionConfig(sample_steps=50),
        train=TrainConfig(steps=NAV_BODY_STEPS if stage == "nav-body" else 2000, batch_size=32, lr=1e-3, lr_schedule="cosine", warmup_steps=100,
                          ema_decay=0.999, log_every=50, save_every=500, bucket_batches=16,
                          known_weight=200.0 if stage == "body-object" else 20.0,
                          collision_weight=100.0, root_weight=20.0,
                          foot_contact_weight=10.0, joint_position_weight=10.0, joint_velocity_weight=50.0,
                          bone_length_weight=50.0, rotation_position_weight=5.0, pose_range_weight=10.0,
                          penetration_weight=0.03 if stage == "body-object" else 0.0),
    )


PRESETS: dict[str, Callable[[str], RunConfig]] = {"small": _small, "paper": _paper}
STAGES: tuple[str, ...] = typing.get_args(Stage)
SCENE_BRANCHES: tuple[str, ...] = typing.get_args(SceneBranch)


def with_stage(cfg: RunConfig, stage: str) -> RunConfig:
    """`cfg` set up for `stage`: its name, the frame size it models (5-d root for navigation,
    268-d interaction vector for the full body and nav-body) and, for nav-scene and nav-body,
    the ControlNet floor-map branch."""
    if stage not in STAGES:
        raise ValueError(f"unknown stage {stage!r} (expected one of {STAGES})")
    cfg.stage = stage
    cfg.scene.branch = "controlnet" if stage in ("nav-scene", "nav-body") else "none"
    cfg.denoiser.feature_dim = 268 if stage.startswith("body-") or stage == "nav-body" else 5
    return cfg


def preset(name: str, stage: str = "nav-base") -> RunConfig:
    """A fresh RunConfig of preset `name` (one of `PRESETS`) for `stage` (see `with_stage`)."""
    if name not in PRESETS:
        raise ValueError(f"unknown config preset {name!r} (expected one of {sorted(PRESETS)})")
    return with_stage(PRESETS[name](stage), stage)
