"""The full-body navigation stage `nav-body` (the paper's Table 4 "Ours (full-body rep)"): one
model from text, start pose, goal pelvis and floor map to the whole 268-d body, against the
two-stage pelvis path (nav-scene) then lifting (body-base).

It is nav-scene's design on the body: the floor-map ControlNet branch (`model.nav.scene`) on the
frozen body-base, trained on the Loco-3D-FRONT pairs, each pair's motion in its room, with the
known values of the body stages' "interaction" kind (the first frame's whole pose and the last
frame's pelvis root, `model.body.joints.known_masks`), the body stages' losses and nav-scene's
floor collision J_c. It lives here, not in `model.nav` or `model.body`, because it is both.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pyarrow as pa
import torch
from torch.utils.data import Dataset

from contract.dataset import open_dataset
from contract.errors import DatasetError
from contract.parquet import conform_table, write_table_file
from contract.tables import BODY_SAMPLES, LOCO3DFRONT, NAV_SAMPLES
from model.body.data import body_collate, load_motions, motion_stats
from model.body.foot_planting import foot_planting_correction
from model.body.joints import MASK_KINDS, body_condition, interaction_to_joints
from model.body.sampling import POSE_CHANNELS
from model.body.skeleton import settle_body
from model.core.checkpoint import TrainedModel
from model.core.config import FloorCropConfig
from model.core.data import Progress, item_caption
from model.core.diffusion import GaussianDiffusion, classifier_free
from model.core.seeds import generators
from model.core.text import TextEncoder, build_text_encoder
from model.nav.data import NavPairDataset
from motion.features import ROT6D
from motion.geometry import transform_points
from motion.root import ROOT_DIM, split_interaction_vector

NAV_BODY = "nav-body"


class NavBodyDataset(Dataset):
    """The pairs of one split as whole bodies in their rooms: each pair's 268-d interaction
    vectors (its canonical root and its motion's HumanML3D features, normalised), its floor-map
    crop and, with `floor_distance`, the crop's distance off the walkable floor. Items are
    addressed by `(index, epoch)` as `model.nav.data.NavPairDataset`'s.

    Args:
        root: the Loco-3D-FRONT dataset folder.
        split: "train", "val" or "test".
        crop: the floor-map crop.
        max_frames: longer pairs are skipped.
        seed: global seed for the per-epoch caption choice.
        stats: (mean, std) (268,) to normalise with (the frozen body-base's); None: the split's own.
        floor_distance: items also carry `floor_distance` (nav-scene's J_c needs it).
    """

    def __init__(self, root: Path, split: str, crop: FloorCropConfig, max_frames: int = 196, seed: int = 0,
                 stats: tuple[torch.Tensor, torch.Tensor] | None = None, floor_distance: bool = False) -> None:
        self.nav = NavPairDataset(root, split, crop, max_frames, seed, floor_distance=floor_distance)
        self.motions = load_motions(root, None, split, max_frames, Counter())
        motion_of = dict(zip(*(open_dataset(root, LOCO3DFRONT).table("pairs", split, columns=["sample_id", "motion_id"])
                                .column(name).to_pylist() for name in ("sample_id", "motion_id"))))
        index = {motion: i for i, motion in enumerate(self.motions.sample_ids)}
        pairs = self.nav.pairs
        try:
            self.motion_index = np.array([index[motion_of[sid]] for sid in pairs.sample_ids], dtype=np.int64)
        except KeyError as error:
            raise DatasetError(f"{root}: pair of motion {error} has no usable motion in split {split!r}") from None
        self.mean, self.std = stats if stats is not None else motion_stats(self.motions)
        self.seed = seed

    @property
    def lengths(self) -> np.ndarray:
        return self.nav.pairs.lengths

    def __len__(self) -> int:
        return len(self.nav)

    def vectors(self, index: int) -> np.ndarray:
        """(N, 268) the pair's unnormalised vectors: its root `[x, y, z, sin θ, cos θ]`, then its
        motion's features."""
        p, m = self.nav.pairs, self.motions
        root = p.roots[p.offsets[index]: p.offsets[index + 1]]
        motion = self.motion_index[index]
        features = m.vectors[m.offsets[motion]: m.offsets[motion + 1], ROOT_DIM:]
        return np.concatenate([root[:, :3], root[:, 4:5], root[:, 3:4], features], axis=1)

    def __getitem__(self, key: int | tuple[int, int | None]) -> dict:
        p = self.nav.pairs
        index, text = item_caption(key, p.sample_ids, p.texts, self.seed)
        item = {"sample_id": p.sample_ids[index], "text": text,
                "motion": (torch.from_numpy(self.vectors(index)) - self.mean) / self.std,
                "floor_map": self.nav.crop(index)}
        if self.nav.floor_distance:
            item["floor_distance"] = self.nav.distance(index)
        return item


def nav_body_collate(items: list[dict], pad_to: int | None = None) -> dict:
    """`model.body.data.body_collate` plus `floor_map` (and `floor_distance`) (B, 1, S, S)."""
    batch = body_collate(items, pad_to)
    for name in ("floor_map", "floor_distance"):
        if name in items[0]:
            batch[name] = torch.stack([it[name] for it in items])[:, None]
    return batch


def nav_body_condition(batch: dict, text: torch.Tensor) -> dict:
    """The condition of a collated batch: its own motions known under the "interaction" kind
    (first frame whole, last frame's pelvis root) and its floor maps."""
    kinds = torch.full((len(batch["texts"]),), MASK_KINDS.index("interaction"), device=batch["motion"].device)
    return {**body_condition(batch, text, kinds), "floor_map": batch["floor_map"]}


@torch.no_grad()
def sample_nav_bodies(trained: TrainedModel, dataset: NavBodyDataset, split_limit: int | None, sample_steps: int | None,
                      seed: int, text: TextEncoder, batch_size: int = 16, guidance_scale: float | None = None,
                      foot_planting: float = 0.0, device: str = "cpu",
                      progress: Progress | None = None) -> tuple[pa.Table, list[dict]]:
    """The bodies a nav-body checkpoint generates for the first `split_limit` pairs of `dataset`
    (None: all), each from its pair's start pose, goal pelvis, text and floor map: the
    `model.nav_samples` table of their own pelvis paths (`root` of the output body,
    `root_predicted` the network's x0 at the last step, before the sampler imposes the goal:
    the paper's goal errors are measured on it) and the `model.body_samples` rows of the bodies
    (planted by `foot_planting`, on the skeleton, `root` their own path). Each sample's noise
    comes from (seed, sample_id)."""
    run = trained.config
    if run.stage != NAV_BODY:
        raise ValueError(f"full-body navigation needs a {NAV_BODY} checkpoint, got {run.stage}")
    diffusion = GaussianDiffusion.cosine(run.diffusion.num_steps).respaced(sample_steps or run.diffusion.sample_steps)
    scale = run.diffusion.guidance_scale if guidance_scale is None else guidance_scale
    model = trained.model.to(device)
    denoiser = classifier_free(model, scale)
    mean, std = trained.mean.to(device), trained.std.to(device)
    count = len(dataset) if split_limit is None else min(split_limit, len(dataset))
    paths: dict[str, list] = {name: [] for name in NAV_SAMPLES.names}
    bodies = []
    to_world = dataset.nav.pairs.canonical_to_world
    for begin in range(0, count, batch_size):
        batch = nav_body_collate([dataset[i] for i in range(begin, min(begin + batch_size, count))],
                                 pad_to=run.denoiser.max_frames)
        batch = {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
        cond = model.prepare(nav_body_condition(batch, text.encode(batch["texts"]).to(device)))
        known, mask = cond["known"], cond["known_mask"]
        corrections = None
        if foot_planting > 0:
            corrections = foot_planting_correction(foot_planting, known, mask, batch["valid"], mean, std)
        sample, predicted = diffusion.sample_with_prediction(
            denoiser, tuple(batch["motion"].shape), cond, known=known, known_mask=mask, x0_correction=corrections,
            generator=generators(seed, batch["sample_ids"]), device=device)
        vectors, predicted = sample * std + mean, (predicted * std + mean).cpu().numpy()
        joints = interaction_to_joints(vectors).cpu().numpy()
        vectors, masks = vectors.cpu().numpy(), mask.cpu().numpy()
        for row, length in enumerate(batch["length"].tolist()):
            sid = batch["sample_ids"][row]
            pinned = masks[row, :length, POSE_CHANNELS].all(axis=-1)  # the imposed start pose keeps its feet
            body, settled = settle_body(joints[row, :length], pinned,
                                        rotations=vectors[row, :length, ROOT_DIM + ROT6D.start:ROOT_DIM + ROT6D.stop])
            own = vectors[row, :length] if settled is None else settled
            root, features = split_interaction_vector(own)
            paths["sample_id"].append(sid)
            paths["text"].append(batch["texts"][row])
            paths["num_frames"].append(length)
            paths["root"].append(root.astype(np.float32).ravel())
            paths["root_predicted"].append(split_interaction_vector(predicted[row, :length])[0].astype(np.float32).ravel())
            bodies.append({"sample_id": sid, "text": batch["texts"][row], "num_frames": length,
                           "features": features.astype(np.float32), "root": root.astype(np.float32),
                           "joints": body.astype(np.float32),
                           "joints_world": transform_points(to_world[begin + row], body).astype(np.float32),
                           "joints_network": joints[row, :length].astype(np.float32)})
        if progress is not None:
            progress(len(batch["sample_ids"]))
    return conform_table(paths, NAV_SAMPLES, "samples"), bodies


def nav_bodies_to_parquet(trained: TrainedModel, data: Path, split: str, out: Path, bodies_out: Path,
                          limit: int | None = None, sample_steps: int | None = None, seed: int = 0,
                          text: TextEncoder | None = None, foot_planting: float = 0.0, batch_size: int = 16,
                          guidance_scale: float | None = None, device: str = "cpu",
                          progress: Progress | None = None) -> Path:
    """`sample_nav_bodies` of the pairs of `split` of the Loco-3D-FRONT folder `data`: their
    paths to `out` (`model.nav_samples`, what `evaluate` scores) and their bodies to
    `bodies_out` (`model.body_samples`, what `evaluate-body lift` and the evaluator score)."""
    run = trained.config
    dataset = NavBodyDataset(data, split, run.floor_crop, run.denoiser.max_frames, seed, (trained.mean, trained.std))
    table, bodies = sample_nav_bodies(trained, dataset, limit, sample_steps, seed,
                                      text or build_text_encoder(run.text_encoder), batch_size, guidance_scale,
                                      foot_planting, device, progress)
    write_table_file(Path(out), table, NAV_SAMPLES)
    write_table_file(Path(bodies_out), bodies, BODY_SAMPLES)
    return Path(out)
