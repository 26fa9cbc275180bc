"""The SAMP augmentation build: chairs (stage `chairs`), takes -> fitted samples (`interactions`).

Both stages are plain per-shard functions that the executor in `pipelines` runs locally or on
Ray. Splits are by take (a take's samples and their mirrors together) and by chair (a take only
gets chairs of its split, so test samples show chairs never seen in training).

Per take: read, retarget to HumanML3D's skeleton, detect phases (or read a label file), cut
segments; for each group of seated events a segment sits in, fit `chairs_per_group` chairs of
the split at once (`sampaug.fitting`); every segment then takes accepted fits in a seeded order
until one passes the independent check (`sampaug.verify`) on the joints it stores. Rejected fits,
takes and segments become rows of `rejects` with their reason and losses.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from contract.dataset import open_dataset
from contract.tables import SAMPAUG
from motion.errors import MotionInputError
from motion.features import retarget_to_target_skeleton
from motion.mirror import mirror_caption, mirror_motion_id
from motion.proxy import BodyProxy
from motion.seeding import SplitConfig, item_rng, ranked_split
from sampaug.bps import make_basis
from sampaug.captions import detect_style, read_annotations, segment_captions
from sampaug.chair_pool import PooledChair, cached_chair, chair_row
from sampaug.chair_source import SEATING_CATEGORIES, select_chairs
from sampaug.fitting import FitConfig, FitResult, fit_chairs
from sampaug.samples import SampleFrames, canonical_bps, interaction_columns, mirror_object_transform, sample_frames
from sampaug.segment import Segment, SegmentConfig, cut_segments, detect_phases, read_phase_labels
from sampaug.take_splits import take_splits
from sampaug.takes import PICKLE_SUFFIX, find_takes, read_take, take_id_of
from sampaug.verify import VerifyConfig, VerifyReport, verify_fit
from sampaug.watertight import ChairRejected

CONTACT_REGIONS = ("buttocks", "thighs", "back")


@dataclass(frozen=True)
class SampAugBuildConfig:
    """Everything that determines a SAMP augmentation build's bytes.

    Args:
        samp: folder of sitting takes (`*.bvh`, `*_stageII.pkl`).
        future: 3D-FUTURE-model folder with `model_info.json` (real or procedural chairs).
        out: the dataset directory.
        smplx_model: SMPL-X model folder (`SMPLX_<GENDER>.npz` in it or in its `smplx/`), needed
            for `*_stageII.pkl` takes.
        labels: optional folder of per-take phase label files `<take_id>.json`, which replace
            the detected phases of that take.
        annotations: optional caption file (segment id -> captions), which replaces the
            generated captions of the segments it names.
        test_takes: optional file of take ids (one per line) that form the test split; default:
            the official TeSMo test takes (chair_mo019, armchair019, highstool019,
            reebokstep020) that the SAMP folder holds, else a seeded draw.
        seed: global seed; every item's generator derives from it and the item id.
        max_takes: keep only the first N takes (sorted ids) when set (debug runs).
        takes_per_shard: takes per interactions shard (one task of the executor).
        chairs_per_shard: models per chairs shard (loading and watertight repair).
        chair_categories: the `model_info.json` categories that are seats to fit.
        chairs_per_group: chairs fitted at once to a group of seated events of a take (the
            seated phases a segment sits in); segments draw their chair from the accepted fits.
        min_fits_per_group: a group stops trying chairs once this many fits are accepted.
        max_chairs_per_group: a group stops after this many chairs were tried.
        sdf_resolution: cells per side of each chair's signed-distance grid used by the fit.
        num_captions: generated captions per segment.
        bps_points: basis points stored in the manifest and per row (paper: 1024).
        bps_radius: radius (m) of the ball the basis points are drawn in (paper: 1 m).
    """

    samp: str
    future: str
    out: str
    smplx_model: str | None = None
    labels: str | None = None
    annotations: str | None = None
    test_takes: str | None = None
    seed: int = 0
    max_takes: int | None = None
    takes_per_shard: int = 1
    chairs_per_shard: int = 16
    chair_categories: tuple[str, ...] = SEATING_CATEGORIES
    chairs_per_group: int = 8
    min_fits_per_group: int = 4
    max_chairs_per_group: int = 32
    sdf_resolution: int = 64
    num_captions: int = 3
    bps_points: int = 1024
    bps_radius: float = 1.0
    splits: SplitConfig = SplitConfig()
    segments: SegmentConfig = field(default_factory=SegmentConfig)
    fit: FitConfig = FitConfig()
    verify: VerifyConfig = VerifyConfig()


# --- stage 1: chairs --------------------------------------------------------------------------

def chair_items(config: SampAugBuildConfig) -> dict[str, list[str]]:
    """Seating model ids by split (seeded rank, as houses are split)."""
    ids = [m.model_id for m in select_chairs(config.future, config.chair_categories)]
    return ranked_split(ids, config.seed, "chair", config.splits.val, config.splits.test)


def build_chairs_shard(task) -> dict:
    """Load and repair the chairs of one shard: rows, or rejects with the reason."""
    config: SampAugBuildConfig = task.config
    models = {m.model_id: m for m in select_chairs(config.future, config.chair_categories)}
    rows, rejects = [], []
    for model_id in task.item_ids:
        try:
            rows.append(chair_row(models[model_id], task.split))
        except ChairRejected as error:
            rejects.append({"item": model_id, "reason": "chair_rejected", "details": str(error)})
    return {"tables": {"chairs": rows, "chair_rejects": rejects},
            "counts": {"chairs": len(rows)}}


@lru_cache(maxsize=4)
def split_chairs(out: str, split: str) -> tuple[str, ...]:
    """The accepted chairs of a split, read back from the chairs stage's shards."""
    chairs = open_dataset(Path(out), SAMPAUG, stage="chairs").table("chairs", split, columns=["model_id"])
    return tuple(sorted(chairs.column("model_id").to_pylist()))


# --- stage 2: interactions --------------------------------------------------------------------

def take_items(config: SampAugBuildConfig) -> tuple[dict[str, list[str]], int, dict]:
    """Take files (relative to the SAMP folder) by split (`sampaug.take_splits`), how many
    alternates were left out, and the split rule used: SAMP ships each take as BVH and as SMPL-X
    pickle; one file per take id is used (the pickle when `smplx_model` is given, else the BVH)."""
    samp = Path(config.samp)
    by_take: dict[str, list[Path]] = {}
    for path in find_takes(samp):
        by_take.setdefault(take_id_of(path), []).append(path)
    prefer_pickle = config.smplx_model is not None
    chosen = [sorted(paths, key=lambda p: p.name.endswith(PICKLE_SUFFIX) != prefer_pickle)[0]
              for _, paths in sorted(by_take.items())]
    names = [str(p.relative_to(samp)) for p in chosen]
    if config.max_takes is not None:
        names = names[: config.max_takes]
    alternates = sum(len(paths) - 1 for paths in by_take.values())
    test_takes = Path(config.test_takes) if config.test_takes else None
    items, record = take_splits(names, config.seed, config.splits, test_takes)
    return items, alternates, record


def basis(config: SampAugBuildConfig) -> np.ndarray:
    """The build's BPS basis (stored in the manifest)."""
    return make_basis(config.bps_points, config.bps_radius, config.seed)


@lru_cache(maxsize=4)
def _annotations(path: str | None) -> dict[str, list[str]]:
    return read_annotations(Path(path)) if path else {}


@dataclass(frozen=True)
class _Proxy:
    """The body proxy and its contact masks."""

    body: BodyProxy
    masks: dict[str, np.ndarray]

    @classmethod
    @lru_cache(maxsize=1)
    def default(cls) -> _Proxy:
        body = BodyProxy.default()
        return cls(body, {name: body.region_mask(name) for name in CONTACT_REGIONS})


class _TakeBuild:
    """The rows of one take (see the module docstring): `run` yields them segment by segment;
    `rejects` and `counts` fill as it runs."""

    def __init__(self, config: SampAugBuildConfig, split: str, name: str) -> None:
        self.config, self.split, self.name = config, split, name
        self.rejects: list[dict] = []
        self.counts: Counter[str] = Counter()
        self.proxy = _Proxy.default()
        self.chairs = split_chairs(config.out, split)
        self.basis = basis(config)

    def reject(self, item: str, reason: str, details: str) -> None:
        self.rejects.append({"item": item, "reason": reason, "details": details})

    def run(self) -> Iterator[dict]:
        config = self.config
        path = Path(config.samp) / self.name
        try:
            take = read_take(path, Path(config.smplx_model) if config.smplx_model else None)
            joints = retarget_to_target_skeleton(take.joints)
            label_file = Path(config.labels) / f"{take.take_id}.json" if config.labels else None
            if label_file is not None and label_file.is_file():
                phases = read_phase_labels(label_file, len(joints))
                self.counts["takes_labelled"] += 1
            else:
                phases = detect_phases(joints, config.segments)
            segments = cut_segments(take.take_id, phases, config.segments, config.seed)
        except MotionInputError as error:
            self.reject(self.name, error.kind, str(error))
            return
        self.counts["takes"] += 1
        self.counts["segments"] += len(segments)
        if not self.chairs:
            for segment in segments:
                self.reject(segment.segment_id, "no_chairs_in_split", self.split)
            return
        pools = {group: self.fit_group(take.take_id, joints, segments, group)
                 for group in sorted({s.events for s in segments})}
        for segment in segments:
            yield from self.segment_rows(joints, phases, segment, pools[segment.events])

    def fit_group(self, take_id: str, joints: np.ndarray, segments: list[Segment],
                  group: tuple[int, ...]) -> list[FitResult]:
        """Fit chairs of the split (a seeded order) to the seated frames of a group of events,
        `chairs_per_group` at a time, until `min_fits_per_group` are accepted or
        `max_chairs_per_group` have been tried."""
        config = self.config
        frames = np.unique(np.concatenate([s.seated_frames for s in segments if s.events == group]))
        name = f"{take_id}/events-{'-'.join(map(str, group))}"
        order = item_rng(config.seed, f"chairs:{name}").permutation(len(self.chairs))
        order = order[: config.max_chairs_per_group]
        points = self.proxy.body.pose(joints[frames])
        accepted: list[FitResult] = []
        for begin in range(0, len(order), config.chairs_per_group):
            if len(accepted) >= config.min_fits_per_group:
                break
            chunk = [self.chairs[i] for i in order[begin:begin + config.chairs_per_group]]
            fit_seed = int(item_rng(config.seed, f"fit:{name}:{begin}").integers(2**31))
            for result in fit_chairs(points, self.proxy.masks, [self.chair(c).sdf for c in chunk], config.fit, fit_seed):
                self.counts["fits"] += 1
                if not result.accepted:
                    self.counts["fits_rejected"] += 1
                    self.reject(f"{name}/{result.model_id}", "fit_rejected",
                                json.dumps({"reason": result.reason, "losses": result.losses}, sort_keys=True))
                    continue
                # The fit's grid SDF approximates the scaled chair; check the exact mesh once
                # here rather than letting every segment of the group find out.
                report = verify_fit(self.chair(result.model_id).mesh, result.object_to_world, points,
                                    self.proxy.masks, joints[frames, 0], config.verify, config.fit)
                if not report.ok:
                    self.counts["fits_failed_verification"] += 1
                    self.reject(f"{name}/{result.model_id}", "fit_failed_verification",
                                json.dumps({"reason": report.reason, "losses": result.losses}, sort_keys=True))
                    continue
                accepted.append(result)
        self.counts["fits_accepted"] += len(accepted)
        return accepted

    def chair(self, model_id: str) -> PooledChair:
        """A chair the chairs stage accepted, loaded once per process."""
        return cached_chair(self.config.future, model_id, self.config.chair_categories,
                            self.config.sdf_resolution)

    def verify(self, frames: SampleFrames, seated: np.ndarray, fit: FitResult) -> VerifyReport:
        joints = frames.joints_world[seated].astype(np.float64)
        points = self.proxy.body.pose(joints)
        return verify_fit(self.chair(fit.model_id).mesh, fit.object_to_world, points, self.proxy.masks,
                          joints[:, 0], self.config.verify, self.config.fit)

    def segment_rows(self, joints: np.ndarray, phases, segment: Segment, pool: list[FitResult]) -> list[dict]:
        """The segment's row and its mirror, or none (then a reject says why)."""
        if not pool:
            self.reject(segment.segment_id, "no_chair_fits", f"no accepted fit for events {segment.events}")
            return []
        seated = segment.seated_frames - segment.start
        seated = seated[seated < segment.end - segment.start - 1]
        try:
            frames = sample_frames(joints, segment.start, segment.end, seated)
        except ValueError as error:
            self.reject(segment.segment_id, "bad_motion", str(error))
            return []
        order = item_rng(self.config.seed, f"chair-choice:{segment.segment_id}").permutation(len(pool))
        failures = []
        for index in order:
            fit = pool[index]
            report = self.verify(frames, seated, fit)
            self.counts["verifications"] += 1
            if report.ok:
                break
            self.counts["verifications_failed"] += 1
            failures.append(f"{fit.model_id}: {report.reason}")
        else:
            self.reject(segment.segment_id, "verify_failed", "; ".join(failures))
            return []
        texts = _annotations(self.config.annotations).get(segment.segment_id)
        if texts is None:
            style = detect_style(joints, segment, phases)
            texts = segment_captions(segment, style, self.config.seed, self.config.num_captions)
        return [self.row(segment, frames, seated, texts, fit, report, mirrored=False),
                self.row(segment, frames.mirrored(), seated, [mirror_caption(t) for t in texts],
                         fit, report, mirrored=True)]

    def row(self, segment: Segment, frames: SampleFrames, seated: np.ndarray, texts: list[str],
            fit: FitResult, report: VerifyReport, mirrored: bool) -> dict:
        object_to_world = mirror_object_transform(fit.object_to_world) if mirrored else fit.object_to_world
        bps, center = canonical_bps(self.basis, self.chair(fit.model_id).mesh, object_to_world,
                                    frames.canonical_to_world)
        columns = interaction_columns(frames)
        return {
            "sample_id": mirror_motion_id(segment.segment_id) if mirrored else segment.segment_id,
            "segment_id": segment.segment_id, "take_id": segment.take_id,
            "segment_type": segment.segment_type, "mirrored": mirrored, "split": self.split,
            "texts": list(texts), "fps": 20.0, "num_frames": frames.num_frames,
            "take_start_frame": segment.start, "take_end_frame": segment.end,
            "seated_frames": seated.astype(np.int32),
            "joints_world": frames.joints_world.ravel(), "features": frames.features.ravel(),
            "root": columns["root"].ravel(), "interaction": columns["interaction"].ravel(),
            "canonical_to_world": frames.canonical_to_world.ravel(),
            "model_id": fit.model_id, "object_category": self.chair(fit.model_id).model.category,
            "object_to_world": object_to_world.ravel(), "bps_object": bps, "bps_center": center,
            "start_interaction": columns["start_interaction"], "start_root": columns["start_root"],
            "goal_root": columns["goal_root"],
            "fit_yaw": fit.params.yaw, "fit_scale": fit.params.scale,
            "fit_height_scale": fit.params.height_scale,
            "fit_losses": json.dumps(fit.losses, sort_keys=True),
            "verify_contact_distance": report.mean_contact_distance,
            "verify_penetrating_fraction": report.penetrating_frame_fraction,
            "verify_max_depth": report.max_depth, "verify_seat_hit_fraction": report.seat_hit_fraction,
            "recovery_residual": frames.fit_residual,
        }


@contextmanager
def _one_torch_thread():
    """Fits in one torch thread: float reductions then run in one order whatever the executor
    (Ray workers, for one, start with another thread count), so same seed, same bytes. Builds
    parallelise over processes instead."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def build_interactions_shard(task) -> dict:
    """Segment, caption, fit and mirror the takes of one shard: the interactions come as a
    generator (written a row group at a time); rejects and counts fill as it runs."""
    rejects: list[dict] = []
    counts: Counter[str] = Counter(samples=0)
    return {"tables": {"interactions": _interaction_rows(task, rejects, counts), "rejects": rejects},
            "counts": counts}


def _interaction_rows(task, rejects: list[dict], counts: Counter[str]) -> Iterator[dict]:
    """The shard's interaction rows in take order; fills `rejects` and `counts` on the way."""
    config: SampAugBuildConfig = task.config
    with _one_torch_thread():
        for name in task.item_ids:
            take = _TakeBuild(config, task.split, name)
            for row in take.run():
                counts["samples"] += 1
                yield row
            rejects += take.rejects
            counts.update(take.counts)
