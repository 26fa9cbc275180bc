"""`make eval`: the paper's Tables 1, 2 and 4 from the checkpoints `make train` wrote.

Every run row is sampled with `EvalConfig.seeds` sampling seeds at `sample_steps` respaced
steps: navigation rows sample the split's pairs and lift them to bodies with body-base,
interaction rows generate the SAMP augmentation's split, and Table 4's OmniControl in-painting
row ("guide-lift") lifts the nav-scene row's trajectories of the same seeds by guidance
(`lift --inpainting guide`), after them, and is scored on the bodies' own pelvis, as the
full-body representation's row ("nav-body") is, whose checkpoint generates the bodies at once. Samples are cached per row and seed
under REPORTS/samples/<row>/ beside a `settings.json` (the settings and each checkpoint's
SHA-256): a rerun with the same settings scores the same files, so it reproduces the numbers;
changed settings or checkpoints resample that row. Seed 0 of an unguided row reuses the
samples `make train` wrote when RUNS/stages.json's settings match (same split, seed 0, the
same resolved step count, no limit).

Scoring uses `model.nav.metrics` (goal errors, collisions), `model.body.metrics` (foot skating,
penetration) and the text-motion evaluator RUNS/evaluator (FID, R-precision, diversity).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import shutil
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import torch

from contract.atomic import atomic_write_json
from contract.dataset import dataset_dir, open_dataset
from contract.parquet import read_table_file
from contract.tables import BODY_SAMPLES, INTERACTION_SAMPLES, INTERACTIONS, LOCO3DFRONT, PAIRS, SAMPAUG
from model.body import metrics as body_metrics
from model.body.interact import interactions_to_parquet
from model.body.lift import lift_to_parquet
from model.body.sampling import BodySampleConfig
from model.body.trajectory_guidance import TRAJECTORY_WEIGHT, InpaintingConfig
from model.core.config import LIFT_FOOT_PLANTING
from model.core.data import Progress
from model.evaluator.metrics import frechet_distance, score_samples
from model.evaluator.net import load_evaluator
from model.nav.metrics import SplitEvaluator, summarise
from model.nav.sample import SampleConfig, sample_to_parquet
from model.stages.nav_body import nav_bodies_to_parquet
from model.stages.trained import model_from_checkpoint
from motion.features import features_to_joints
from pipelines.evaluation.report import summarise_row, write_figures, write_tables
from pipelines.evaluation.rows import (
    EXTRA_RUNS,
    INTERACTION_GROUND_TRUTH,
    NAV_GROUND_TRUTH,
    Row,
    table_rows,
    train_command,
)
from pipelines.jobs import Job, run_jobs
from pipelines.train import LEDGER, LIFT, samples_path, split_rows

log = logging.getLogger(__name__)
SAMPLES = "samples"
LIFT_BASE = "body-base"
# Rows whose samples are a navigation file and a bodies file (`-lift`), scored by `Scorer.nav`.
LIFTED_KINDS = ("nav", "guide-lift", "nav-body")
# Rows whose bodies body-base lifts along navigation trajectories.
BASE_LIFTED = ("nav", "guide-lift")


@dataclass
class EvalConfig:
    """What `make eval` samples and scores.

    Args:
        split: the pairs and SAMP augmentation rows sampled and scored.
        seeds: sampling seeds 0 .. seeds-1 per row (mean and 95 percent interval over them).
        sample_steps: respaced denoising steps of every sampling.
        limit: at most this many pairs / rows of the split (None: all; R-precision needs >= 32).
        nav_goal_weight: navigation guidance J_g of the guided rows (the paper: 30).
        collision_weight: navigation guidance J_c of the guided rows (the paper: 1000).
        interaction_goal_weight: interaction guidance J_g of the guided rows (the paper: 1000,
            which overshoots with these models), chosen on the SAMP augmentation's val split (132
            rows, seeds 0 and 1, body-object, J_p 1): goal position error 0.113 / 0.116 m at 100,
            0.087 / 0.094 at 200, 0.128 at 400. `generate` keeps its own 100 (`GenerateConfig`).
        penetration_weight: interaction guidance J_p of the guided rows (the paper's 10 is on
            its mean depth through the denoiser; ours is a step on x0 itself, `model.core.guidance`).
        foot_planting: stiffness of the foot planting when lifting the navigation rows
            (`model.body.foot_planting`; 0: none).
        trajectory_weight: Table 4's OmniControl in-painting row: the weight of its trajectory
            objective (`lift --inpainting guide --trajectory-weight`).
        repeats: R-precision shuffles per seed.
        workers: parallel sampling processes.
        figure_pairs: pairs drawn in the top-down figure.
    """

    split: str = "test"
    seeds: int = 3
    sample_steps: int = 10
    limit: int | None = None
    nav_goal_weight: float = 30.0
    collision_weight: float = 1000.0
    interaction_goal_weight: float = 200.0
    penetration_weight: float = 1.0
    foot_planting: float = LIFT_FOOT_PLANTING
    trajectory_weight: float = TRAJECTORY_WEIGHT
    repeats: int = 20
    workers: int = 2
    figure_pairs: int = 4


def fingerprint(path: Path) -> str:
    """SHA-256 of a file (a checkpoint: cached samples are valid only for the same weights)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class SampleCache:
    """REPORTS/samples/<row>/seed-<s>[-lift].parquet, valid while `settings.json` matches."""

    def __init__(self, reports: Path, runs: Path, cfg: EvalConfig) -> None:
        self.root, self.runs, self.cfg = Path(reports) / SAMPLES, Path(runs), cfg

    def path(self, row: Row, seed: int, lifted: bool = False) -> Path:
        return self.folder_path(row.folder, seed, lifted)

    def folder_path(self, folder: str, seed: int, lifted: bool = False) -> Path:
        return self.root / folder / f"seed-{seed}{'-lift' if lifted else ''}.parquet"

    def checkpoints(self, row: Row) -> dict[str, Path]:
        used = {row.run: self.runs / row.run / "last.pt"}
        if row.kind in BASE_LIFTED:
            used[LIFT_BASE] = self.runs / LIFT_BASE / "last.pt"
        return used

    def settings(self, row: Row) -> dict:
        cfg = self.cfg
        weights = {"interaction": (cfg.interaction_goal_weight, cfg.penetration_weight)}.get(
            row.kind, (cfg.nav_goal_weight, cfg.collision_weight))
        settings = {"split": cfg.split, "sample_steps": cfg.sample_steps, "limit": cfg.limit,
                    "guidance": list(weights) if row.guided else None,
                    **({"foot_planting": cfg.foot_planting} if row.kind in LIFTED_KINDS else {}),
                    "checkpoints": {name: fingerprint(path) for name, path in self.checkpoints(row).items()}}
        if row.kind == "guide-lift":
            settings["lifting"] = {"trajectories": row.lifts, **dataclasses.asdict(self.inpainting())}
        return settings

    def inpainting(self) -> InpaintingConfig:
        """How the "guide-lift" rows lift."""
        return InpaintingConfig("guide", self.cfg.trajectory_weight)

    def prepare(self, row: Row) -> list[int]:
        """The seeds of `row` still to sample; drops the row's files made with other settings."""
        folder, settings = self.root / row.key, self.settings(row)
        stored = folder / "settings.json"
        if stored.is_file() and json.loads(stored.read_text()) != settings:
            log.warning("%s: settings or checkpoints changed; resampling", folder)
            shutil.rmtree(folder)
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_json(stored, settings)
        self._reuse_train_samples(row)
        return [s for s in range(self.cfg.seeds)
                if not (self.path(row, s).is_file()
                        and (row.kind not in LIFTED_KINDS or self.path(row, s, True).is_file()))]

    def _reuse_train_samples(self, row: Row) -> None:
        """Copy `make train`'s seed-0 samples of an unguided row when they match the settings."""
        ledger = self.runs / LEDGER
        if row.guided or row.kind not in ("nav", "interaction") or self.cfg.limit is not None or not ledger.is_file():
            return
        trained = json.loads(ledger.read_text())["settings"]
        config = json.loads((self.runs / row.run / "config.json").read_text())
        steps = trained.get("sample_steps") or config["diffusion"]["sample_steps"]
        if (trained.get("split"), trained.get("seed"), trained.get("guidance_scale"), steps) != \
                (self.cfg.split, 0, None, self.cfg.sample_steps):
            return
        sources = {self.path(row, 0): samples_path(self.runs, row.run, self.cfg.split)}
        if row.kind == "nav":
            # make train lifts the nav-scene samples only (a ledger from before foot planting: none).
            if row.run != "nav-scene" or trained.get("foot_planting", 0.0) != self.cfg.foot_planting:
                return
            sources[self.path(row, 0, True)] = samples_path(self.runs, LIFT, self.cfg.split)
        if all(source.is_file() for source in sources.values()):
            for target, source in sources.items():
                if not target.is_file():
                    shutil.copyfile(source, target)


def _nav_job(checkpoint: Path, lifter: Path, dataset: Path, out: Path, lifted: Path, sampling: SampleConfig,
             body: BodySampleConfig, progress: Progress) -> None:
    torch.set_num_threads(1)
    sample_to_parquet(model_from_checkpoint(checkpoint), dataset, out, sampling, progress=progress)
    lift_to_parquet(model_from_checkpoint(lifter), out, dataset, lifted, body, progress=progress)


def _guide_lift_job(lifter: Path, trajectories: Path, dataset: Path, lifted: Path, pelvis: Path,
                    body: BodySampleConfig, inpainting: InpaintingConfig, progress: Progress) -> None:
    torch.set_num_threads(1)
    lift_to_parquet(model_from_checkpoint(lifter), trajectories, dataset, lifted, body, progress=progress,
                    inpainting=inpainting, pelvis_out=pelvis)


def _nav_body_job(checkpoint: Path, dataset: Path, split: str, out: Path, bodies: Path, limit: int | None,
                  body: BodySampleConfig, progress: Progress) -> None:
    torch.set_num_threads(1)
    nav_bodies_to_parquet(model_from_checkpoint(checkpoint), dataset, split, out, bodies, limit, body.sample_steps,
                          body.seed, foot_planting=body.foot_planting, progress=progress)


def _interaction_job(checkpoint: Path, dataset: Path, split: str, out: Path, body: BodySampleConfig,
                     limit: int | None, goal_weight: float, penetration_weight: float, progress: Progress) -> None:
    torch.set_num_threads(1)
    interactions_to_parquet(model_from_checkpoint(checkpoint), dataset, split, out, body, limit, goal_weight=goal_weight,
                            penetration_weight=penetration_weight, progress=progress)


def row_commands(row: Row, data: Path, runs: Path, cache: SampleCache, cfg: EvalConfig, seed: str = "S") -> str:
    """The split commands that produce the samples of one seed of `row`."""
    out = cache.root / row.folder / f"seed-{seed}.parquet"
    common = f"--sample-steps {cfg.sample_steps} --seed {seed}" + (f" --limit {cfg.limit}" if cfg.limit else "")
    checkpoint = runs / row.run / "last.pt"
    lift = (f"python -m pipelines lift --checkpoint {runs}/{LIFT_BASE}/last.pt --data {data} "
            f"--sample-steps {cfg.sample_steps} --seed {seed} --foot-planting {cfg.foot_planting}")
    if row.kind == "guide-lift":
        # The trajectories of the row it lifts, sampled as that row samples them.
        trajectories = cache.root / row.lifts / f"seed-{seed}.parquet"
        inpainting = cache.inpainting()
        return (f"python -m pipelines sample --checkpoint {checkpoint} --data {data} --split {cfg.split} {common} "
                f"--out {trajectories} && {lift} --trajectories {trajectories} --inpainting {inpainting.inpainting} "
                f"--trajectory-weight {inpainting.trajectory_weight} --out {out.with_name(f'seed-{seed}-lift.parquet')} "
                f"--pelvis-out {out}")
    if row.kind == "nav-body":
        return (f"python -m pipelines sample --checkpoint {checkpoint} --data {data} --split {cfg.split} {common} "
                f"--foot-planting {cfg.foot_planting} --out {out} "
                f"--bodies-out {out.with_name(f'seed-{seed}-lift.parquet')}")
    if row.kind == "nav":
        guidance = f" --goal-weight {cfg.nav_goal_weight} --collision-weight {cfg.collision_weight}" if row.guided else ""
        return (f"python -m pipelines sample --checkpoint {checkpoint} --data {data} --split {cfg.split} {common}"
                f"{guidance} --out {out} && {lift} --trajectories {out} "
                f"--out {out.with_name(f'seed-{seed}-lift.parquet')}")
    guidance = (f" --goal-weight {cfg.interaction_goal_weight} --penetration-weight {cfg.penetration_weight}"
                if row.guided else "")
    return (f"python -m pipelines interact --checkpoint {checkpoint} --data {data} --split {cfg.split} {common}"
            f"{guidance} --out {out}")


def sample_rows(rows: list[Row], data: Path, runs: Path, cache: SampleCache, cfg: EvalConfig) -> None:
    """Sample every missing (row, seed) of the run rows, in `cfg.workers` processes; the
    "guide-lift" rows after the rest (they lift the trajectories of other rows)."""
    nav_data, sampaug = dataset_dir(data, LOCO3DFRONT), dataset_dir(data, SAMPAUG)
    pairs = split_rows(nav_data, "pairs", cfg.split, cfg.limit)
    interactions = split_rows(sampaug, "interactions", cfg.split, cfg.limit)
    jobs = []
    for row in [r for r in rows if r.kind != "guide-lift"]:
        for seed in cache.prepare(row):
            body = BodySampleConfig(sample_steps=cfg.sample_steps, seed=seed)
            checkpoint = runs / row.run / "last.pt"
            if row.kind == "nav":
                weights = (cfg.nav_goal_weight, cfg.collision_weight) if row.guided else (0.0, 0.0)
                sampling = SampleConfig(cfg.split, cfg.limit, cfg.sample_steps, seed=seed, goal_weight=weights[0],
                                        collision_weight=weights[1])
                jobs.append(Job(_nav_job, (checkpoint, runs / LIFT_BASE / "last.pt", nav_data, cache.path(row, seed),
                                           cache.path(row, seed, True), sampling,
                                           dataclasses.replace(body, foot_planting=cfg.foot_planting)), 2 * pairs))
            elif row.kind == "nav-body":
                jobs.append(Job(_nav_body_job, (checkpoint, nav_data, cfg.split, cache.path(row, seed),
                                                cache.path(row, seed, True), cfg.limit,
                                                dataclasses.replace(body, foot_planting=cfg.foot_planting)), pairs))
            else:
                weights = (cfg.interaction_goal_weight, cfg.penetration_weight) if row.guided else (0.0, 0.0)
                jobs.append(Job(_interaction_job, (checkpoint, sampaug, cfg.split, cache.path(row, seed), body,
                                                   cfg.limit, *weights), interactions))
    if jobs:
        run_jobs(jobs, cfg.workers, f"make eval: {len(jobs)} rows x seeds sampled", "motion")
    lifts = [Job(_guide_lift_job, (runs / LIFT_BASE / "last.pt", cache.folder_path(row.lifts, seed), nav_data,
                                   cache.path(row, seed, True), cache.path(row, seed),
                                   BodySampleConfig(sample_steps=cfg.sample_steps, seed=seed, foot_planting=cfg.foot_planting),
                                   cache.inpainting()), pairs)
             for row in rows if row.kind == "guide-lift" for seed in cache.prepare(row)]
    if lifts:
        run_jobs(lifts, cfg.workers, f"make eval: {len(lifts)} rows x seeds lifted by guidance", "motion")


class Scorer:
    """The ground truth and the metric tools of the split, loaded once."""

    def __init__(self, data: Path, runs: Path, cfg: EvalConfig) -> None:
        self.cfg = cfg
        self.split = SplitEvaluator(dataset_dir(data, LOCO3DFRONT), cfg.split)
        self.evaluator = load_evaluator(Path(runs) / "evaluator")
        pairs = open_dataset(dataset_dir(data, LOCO3DFRONT), LOCO3DFRONT).table(
            "pairs", cfg.split, columns=["sample_id", "texts", "num_frames", "features"]).to_pylist()[:cfg.limit]
        self.nav_truth = [{"sample_id": r["sample_id"], "text": r["texts"][0], "num_frames": r["num_frames"],
                           "features": PAIRS.array(r, "features")} for r in pairs]
        sampaug = open_dataset(dataset_dir(data, SAMPAUG), SAMPAUG)
        columns = ["sample_id", "texts", "num_frames", "features", "root", "joints_world", "model_id",
                   "object_to_world", "goal_root"]
        rows = sampaug.table("interactions", cfg.split, columns=columns).to_pylist()[:cfg.limit]
        self.interaction_truth = [{**r, "text": r["texts"][0], "features": INTERACTIONS.array(r, "features")}
                                  for r in rows]
        self.interaction_by_id = {r["sample_id"]: r for r in rows}
        self.future = str(sampaug.source_folder("future"))

    def _text_metrics(self, samples: list[dict], truth: list[dict], seed: int) -> dict[str, float]:
        scored = score_samples(self.evaluator, samples, [r["features"] for r in truth], self.cfg.repeats, seed)
        return {name: scored[name] for name in ("fid", "r_precision_top3", "diversity")}

    def _truth_text_metrics(self, truth: list[dict], seed: int) -> dict[str, float]:
        """R-precision and diversity of ground-truth rows; their FID is the sanity row's, between
        two random halves (the seed draws the halving)."""
        metrics = self._text_metrics(truth, truth, seed)
        embeddings = self.evaluator.embed_motions([r["features"] for r in truth])
        order = np.random.default_rng(seed).permutation(len(embeddings))
        half = len(order) // 2
        metrics["fid"] = frechet_distance(embeddings[order[:half]], embeddings[order[half:]])
        return metrics

    def nav_ground_truth(self, seed: int) -> dict[str, float]:
        """Goal errors and collisions of the stored trajectories; `_truth_text_metrics` and the
        foot skating of the ground-truth bodies."""
        ids = {r["sample_id"] for r in self.nav_truth}
        roots = {sid: root for sid, root in self.split.ground_truth().items() if sid in ids}
        metrics = _nav_metrics(summarise(self.split.score(roots)))
        metrics.update(self._truth_text_metrics(self.nav_truth, seed))
        joints = [{"sample_id": r["sample_id"], "num_frames": r["num_frames"], "root": np.zeros((r["num_frames"], 5)),
                   "joints": features_to_joints(r["features"]), "features": r["features"]} for r in self.nav_truth]
        metrics.update(_body_columns(body_metrics.summarise_lifting(body_metrics.lifting_metrics(joints))))
        return metrics

    def nav(self, trajectories: Path, lifted: Path, seed: int, path_distance: bool = False) -> dict[str, float]:
        """Table 1's metrics of one seed of a navigation row (`trajectories`: the pelvis paths
        scored, `lifted`: the bodies); with `path_distance`, the bodies' largest pelvis distance
        to the trajectories they were lifted along, averaged over the motions."""
        metrics = _nav_metrics(summarise(self.split.score(*self.split.read_samples(trajectories))))
        bodies = read_table_file(lifted, BODY_SAMPLES).to_pylist()
        metrics.update(self._text_metrics(bodies, self.nav_truth, seed))
        lifting = body_metrics.summarise_lifting(body_metrics.lifting_metrics(bodies))
        metrics.update(_body_columns(lifting))
        if path_distance:
            metrics["mean_pelvis_distance_m"] = lifting["mean_pelvis_distance_m"]
        return metrics

    def _geometry(self, samples: list[dict]) -> dict[str, float]:
        summary = body_metrics.summarise_interactions(
            body_metrics.interaction_metrics(samples, self.interaction_by_id, self.future))
        names = ("position_error_m", "orientation_error_rad", "height_error_m", "penetration_m", "penetration_ratio")
        return {**{name: summary[name] for name in names}, **_body_columns(summary)}

    @cached_property
    def _truth_geometry(self) -> dict[str, float]:
        """The ground truth's goal errors, penetration and skating (the same for every seed)."""
        return self._geometry(self.interaction_truth)

    def interaction(self, samples: list[dict], seed: int) -> dict[str, float]:
        """Table 2's metrics of one seed of interaction samples."""
        return {**self._geometry(samples), **self._text_metrics(samples, self.interaction_truth, seed)}

    def interaction_ground_truth(self, seed: int) -> dict[str, float]:
        """Table 2's metrics of the ground-truth rows (`_truth_text_metrics` for FID etc.)."""
        return {**self._truth_geometry, **self._truth_text_metrics(self.interaction_truth, seed)}


def _body_columns(summary: dict) -> dict[str, float]:
    """Foot skating and whether the body is a body (output, and the network's own where known)."""
    names = ("foot_skating_ratio", "off_skeleton_ratio", "implausible_any_ratio", "network_off_skeleton_ratio",
             "network_implausible_any_ratio")
    return {name: summary[name] for name in names if name in summary}


def _nav_metrics(summary: dict) -> dict[str, float]:
    names = ("position_error_m", "orientation_error_rad", "height_error_m", "arrival_position_error_m",
             "collision_ratio")
    return {name: summary[name] for name in names}


def score_row(row: Row, scorer: Scorer, cache: SampleCache, cfg: EvalConfig) -> tuple[list[dict], int]:
    """Per-seed metrics of a run row and its sample count."""
    seeds = range(cfg.seeds)
    if row.kind == NAV_GROUND_TRUTH:
        return [scorer.nav_ground_truth(s) for s in seeds], len(scorer.nav_truth)
    if row.kind == INTERACTION_GROUND_TRUTH:
        return [scorer.interaction_ground_truth(s) for s in seeds], len(scorer.interaction_truth)
    if row.kind in LIFTED_KINDS:
        return [scorer.nav(cache.path(row, s), cache.path(row, s, True), s, row.kind == "guide-lift") for s in seeds], \
            pq.read_metadata(cache.path(row, 0)).num_rows
    samples = [read_table_file(cache.path(row, s), INTERACTION_SAMPLES).to_pylist() for s in seeds]
    return [scorer.interaction(rows, s) for s, rows in zip(seeds, samples)], len(samples[0])


def run_eval(data: Path, runs: Path, reports: Path, cfg: EvalConfig = EvalConfig(), command: str = "") -> dict:
    """Sample (or reuse) and score every row; write REPORTS/tables.json, tables.md, figures/."""
    start = time.perf_counter()
    data, runs, reports = Path(data), Path(runs), Path(reports)
    reports.mkdir(parents=True, exist_ok=True)
    tables = table_rows(runs)
    cache = SampleCache(reports, runs, cfg)
    run_rows = [r for rows in tables.values() for r in rows if r.not_run is None and r.run is not None and not r.shares]
    sample_rows(run_rows, data, runs, cache, cfg)
    sampled = time.perf_counter()
    scorer = Scorer(data, runs, cfg)
    result: dict = {"command": command, "config": dataclasses.asdict(cfg), "data": str(data), "runs": str(runs),
                    "evaluator": str(runs / "evaluator" / "last.pt"), "tables": {}}
    for name, rows in tables.items():
        out = []
        for row in rows:
            entry: dict = {"row": row.key, "label": row.label}
            if row.run is not None:
                entry["checkpoint"] = str(runs / row.run / "last.pt")
            if row.not_run is not None:
                entry.update(status="not run", reason=row.not_run)
                if row.run in EXTRA_RUNS:
                    entry["train_command"] = train_command(runs, data, row.run)
            else:
                per_seed, count = score_row(row, scorer, cache, cfg)
                entry.update(status="run", samples=count, seeds=list(range(cfg.seeds)), metrics=summarise_row(per_seed))
                if row.run is not None:
                    entry["command"] = row_commands(row, data, runs, cache, cfg)
            out.append(entry)
        result["tables"][name] = out
    result["sanity"] = sanity(result["tables"])
    result["wall_seconds"] = {"sampling": round(sampled - start, 1), "scoring": round(time.perf_counter() - sampled, 1)}
    result["figures"] = [str(p) for p in write_figures(reports / "figures", scorer.split, tables["table1_navigation"],
                                                       cache, cfg.figure_pairs)]
    atomic_write_json(reports / "tables.json", result, sort_keys=False)
    write_tables(reports / "tables.md", result)
    (reports / "config.json").write_text(json.dumps(dataclasses.asdict(cfg), indent=2))
    return result


def sanity(tables: dict) -> dict:
    """The sanity rows: FID between two halves of the ground truth (near 0), and whether the
    ground truth's R-precision is above every generated row's."""
    out = {}
    for name, rows in tables.items():
        truth = next((r for r in rows if r["row"].startswith("ground-truth")), None)
        if truth is None:
            continue
        generated = [r for r in rows if r is not truth and r["status"] == "run"]
        top3 = truth["metrics"]["r_precision_top3"]["mean"]
        out[name] = {"ground_truth_half_fid": truth["metrics"]["fid"]["mean"],
                     "ground_truth_r_precision_top3": top3,
                     "ground_truth_r_precision_above_generated":
                         all(top3 > r["metrics"]["r_precision_top3"]["mean"] for r in generated)}
    return out
