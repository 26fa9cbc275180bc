"""Sampling whole bodies from a full-body checkpoint under known values (lifting, interaction).

Every request gives its known values (unnormalised 268-d vectors) and their mask; the known
values are imposed at every denoising step, and the joints are recovered with the sample's own
absolute root (`model.body.joints.interaction_to_joints`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from model.body.foot_planting import foot_planting_correction
from model.body.joints import interaction_to_joints
from model.body.known_blend import known_blend_correction
from model.body.skeleton import settle_body
from model.core.checkpoint import TrainedModel
from model.core.data import Progress
from model.core.diffusion import GaussianDiffusion, Sampler, X0Correction, classifier_free
from model.core.guidance import GuidanceTerm, x0_descent, x0_guidance
from model.core.seeds import generators
from model.core.text import TextEncoder
from motion.features import ROT6D
from motion.root import INTERACTION_DIM, ROOT_DIM


@dataclass
class BodySampleConfig:
    """Options of full-body sampling.

    Args:
        sample_steps: respaced denoising steps (None: the checkpoint's `diffusion.sample_steps`).
        guidance_scale: classifier-free guidance (None: the checkpoint's).
        batch_size: motions per forward pass.
        seed: global seed; each motion's noise comes from (seed, sample_id).
        device: where the network runs.
        foot_planting: stiffness of the foot planting at every step (`model.body.foot_planting`;
            0 leaves it out).
        known_blend: frames over which the miss of each known value (start pose, goal pelvis)
            is faded into the frames around it at every step (`model.body.known_blend`; 0: none).
        sampler: "ddpm" (ancestral) or "ddim" (eta 0; `GaussianDiffusion.sample_with_prediction`).
        skeleton: put each output on the dataset's skeleton with its feet planted by its legs,
            and give it the features of that body (`model.body.skeleton`); False returns the
            network's own joints and features (to look at the network alone).
    """

    sample_steps: int | None = None
    guidance_scale: float | None = None
    batch_size: int = 16
    seed: int = 0
    device: str = "cuda" if torch.cuda.is_available() else "cpu"
    foot_planting: float = 0.0
    known_blend: int = 0
    sampler: Sampler = "ddpm"
    skeleton: bool = True


@dataclass
class BodyRequest:
    """One motion to generate: (N, 268) known values and mask, per-sample condition arrays
    (e.g. the chair's `bps_object` and `bps_center` for the object branch), and optionally a
    mask `faded` (N, 268) of values of `known` that are neither imposed nor shown to the
    network but reached by the known blend alone (the sample ends on them, the frames around
    them shifted towards them), for a value the network was never trained to see."""

    sample_id: str
    text: str
    known: np.ndarray
    mask: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    faded: np.ndarray | None = None

    def held(self) -> np.ndarray:
        """(N, 268) the values the sample ends on: imposed or faded in."""
        return self.mask if self.faded is None else np.maximum(self.mask, self.faded)


@dataclass
class GeneratedBody:
    """One generated motion in its canonical frame: (N, 268) vectors and (N, 22, 3) joints of the
    output body, and the network's own joints (`interaction_to_joints` of its vectors)."""

    sample_id: str
    text: str
    vectors: np.ndarray
    joints: np.ndarray
    network_joints: np.ndarray


def output_body(request: BodyRequest, vectors: np.ndarray, joints: np.ndarray, skeleton: bool = True) -> GeneratedBody:
    """The body of one sampled motion (its vectors (N, 268) and network joints (N, 22, 3)): on
    the skeleton (`settle_body`) unless `skeleton` is off; a pose that gives no features keeps
    the network's vectors beside the settled joints."""
    network = joints.astype(np.float32)
    vectors = vectors.astype(np.float32)
    if not skeleton:
        return GeneratedBody(request.sample_id, request.text, vectors, network, network)
    # Frames whose whole pose is imposed or faded in (e.g. the start pose) keep their feet.
    pinned = np.asarray(request.held())[:, POSE_CHANNELS].all(axis=-1)
    body, settled = settle_body(network, pinned, rotations=vectors[:, ROOT_DIM + ROT6D.start:ROOT_DIM + ROT6D.stop])
    return GeneratedBody(request.sample_id, request.text, vectors if settled is None else settled, body, network)


def chain(corrections: Sequence[X0Correction]) -> X0Correction | None:
    """One x0 correction applying `corrections` in order (None when there is none)."""
    if not corrections:
        return None

    def chained(x0: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        for correction in corrections:
            x0 = correction(x0, t)
        return x0

    return chained


# The direct guidance terms (J_p) move the pose about the pelvis, never the pelvis's root.
POSE_CHANNELS = slice(ROOT_DIM, INTERACTION_DIM)
GuidanceTerms = Callable[[Sequence[BodyRequest], int], list[GuidanceTerm]]
# Extra x0 corrections of a batch of requests (given the batch and its (B, N) valid frames).
Corrections = Callable[[Sequence[BodyRequest], torch.Tensor], list[X0Correction]]


@torch.no_grad()
def generate_bodies(trained: TrainedModel, requests: Sequence[BodyRequest], cfg: BodySampleConfig,
                    text_encoder: TextEncoder, guidance: GuidanceTerms | None = None,
                    progress: Progress | None = None, impose: bool = True,
                    corrections: Corrections | None = None) -> list[GeneratedBody]:
    """The motions of `requests`, in order, from a body-base or body-object checkpoint;
    `progress(n)` hears of every batch.

    `guidance(chunk, num_frames)` gives the weighted objectives (`model.core.guidance.GuidanceTerm`,
    on 268-d vectors in metres padded to `num_frames`) of each batch of requests: test-time
    guidance; its direct terms move only `POSE_CHANNELS`. With `impose` off the known values are
    the network's condition only: nothing is written into x0 or the sample (no known blend, the
    foot planting holds no value). `corrections(chunk, valid)` are applied to x0 first."""
    run = trained.config
    diffusion = GaussianDiffusion.cosine(run.diffusion.num_steps).respaced(cfg.sample_steps or run.diffusion.sample_steps)
    scale = run.diffusion.guidance_scale if cfg.guidance_scale is None else cfg.guidance_scale
    model = trained.model.to(cfg.device)
    denoiser = classifier_free(model, scale)
    mean, std = trained.mean.to(cfg.device), trained.std.to(cfg.device)
    generated = []
    for begin in range(0, len(requests), cfg.batch_size):
        chunk = requests[begin: begin + cfg.batch_size]
        lengths = [len(r.known) for r in chunk]
        known = torch.zeros(len(chunk), run.denoiser.max_frames, INTERACTION_DIM, device=cfg.device)
        mask, held, held_mask = torch.zeros_like(known), torch.zeros_like(known), torch.zeros_like(known)
        for row, request in enumerate(chunk):
            imposed = torch.from_numpy(np.asarray(request.mask, np.float32)).to(cfg.device)
            reached = torch.from_numpy(np.asarray(request.held(), np.float32)).to(cfg.device)
            values = (torch.from_numpy(np.asarray(request.known, np.float32)).to(cfg.device) - mean) / std
            known[row, : lengths[row]] = values * imposed
            mask[row, : lengths[row]] = imposed
            held[row, : lengths[row]] = values * reached
            held_mask[row, : lengths[row]] = reached
        valid = torch.arange(known.shape[1], device=cfg.device)[None] < torch.tensor(lengths, device=cfg.device)[:, None]
        cond = {"text": text_encoder.encode([r.text for r in chunk]).to(cfg.device), "known": known,
                "known_mask": mask, "valid": valid}
        for name in chunk[0].extra:
            cond[name] = torch.from_numpy(np.stack([r.extra[name] for r in chunk]).astype(np.float32)).to(cfg.device)
        terms = [] if guidance is None else guidance(chunk, known.shape[1])
        hook = x0_guidance(terms, mean, std)
        descent = x0_descent(terms, mean, std, POSE_CHANNELS)
        steps = [] if corrections is None else corrections(chunk, valid)
        steps += [] if descent is None else [descent]
        if cfg.known_blend > 0 and impose:
            steps.append(known_blend_correction(held, held_mask, valid, cfg.known_blend))
        if cfg.foot_planting > 0:
            planted = (held, held_mask) if impose else (torch.zeros_like(known), torch.zeros_like(mask))
            steps.append(foot_planting_correction(cfg.foot_planting, *planted, valid, mean, std))
        sample, _ = diffusion.sample_with_prediction(denoiser, tuple(known.shape), model.prepare(cond),
                                                     known=known if impose else None,
                                                     known_mask=mask if impose else None, device=cfg.device,
                                                     x0_guidance=hook, x0_correction=chain(steps),
                                                     generator=generators(cfg.seed, [r.sample_id for r in chunk]),
                                                     sampler=cfg.sampler)
        vectors = sample * std + mean
        joints = interaction_to_joints(vectors).cpu().numpy()
        vectors = vectors.cpu().numpy()
        for row, request in enumerate(chunk):
            n = lengths[row]
            generated.append(output_body(request, vectors[row, :n], joints[row, :n], cfg.skeleton))
        if progress is not None:
            progress(len(chunk))
    return generated
