"""Runs the SAMP augmentation build: the chairs stage, then the interactions stage, one manifest."""

from __future__ import annotations

from pathlib import Path

from contract.atomic import atomic_write_json
from contract.jsonable import to_jsonable
from contract.manifest import Manifest
from contract.tables import (
    CHAIR_REJECTS,
    CHAIRS,
    DATASETS,
    INTERACTIONS,
    SAMPAUG,
    SAMPAUG_REJECTS,
)
from pipelines.build.executor import DatasetSpec, ExecutorConfig, merge_stage_manifests, plan_shards, run_build
from pipelines.build.summary import timed_summary
from sampaug import build as aug

CHAIRS_SPEC = dict(tables={"chairs": CHAIRS, "chair_rejects": CHAIR_REJECTS}, rejects_table="chair_rejects")
INTERACTIONS_SPEC = dict(tables={"interactions": INTERACTIONS, "rejects": SAMPAUG_REJECTS},
                         stats_columns=dict(DATASETS[SAMPAUG].stats))


def build_sampaug(config: aug.SampAugBuildConfig, executor: ExecutorConfig = ExecutorConfig(),
                  processes: list[dict] | None = None) -> Manifest:
    """Build (or resume) the SAMP augmentation into `config.out`; writes the manifest and
    `config.json`. The manifest's `extra` holds the BPS basis and the chair folder. `processes`
    gets an entry per shard built (see `run_build`)."""
    items, alternates, splits = aug.take_items(config)  # before any work: a bad test-takes file
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "config.json", to_jsonable(config))
    extra = {"future": config.future, "samp": config.samp,
             "bps": {"radius": config.bps_radius, "seed": config.seed,
                     "basis": aug.basis(config).astype(float).round(7).tolist()}}
    chairs_spec = DatasetSpec(name=SAMPAUG, stage="chairs",
                              extra=extra, **CHAIRS_SPEC)
    chair_tasks = plan_shards(aug.chair_items(config), config.chairs_per_shard, SAMPAUG, config)
    chairs = run_build(chair_tasks, aug.build_chairs_shard, out, chairs_spec, executor, processes)
    spec = DatasetSpec(name=SAMPAUG, stage="interactions",
                       extra={**extra, "alternate_take_files_left_out": alternates, "splits": splits},
                       **INTERACTIONS_SPEC)
    tasks = plan_shards(items, config.takes_per_shard, SAMPAUG, config)
    interactions = run_build(tasks, aug.build_interactions_shard, out, spec, executor, processes)
    return merge_stage_manifests(out, {"chairs": chairs, "interactions": interactions})


def timed_build(config: aug.SampAugBuildConfig, executor: ExecutorConfig, allow_empty: bool = False) -> dict:
    """Build and return the summary (see `pipelines.build.summary.timed_summary`)."""
    return timed_summary(build_sampaug, config, executor, ("interactions", "chairs"), allow_empty)
