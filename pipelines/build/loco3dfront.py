"""Runs the Loco-3D-FRONT build: the rooms stage, then the pairs stage, one manifest."""

from __future__ import annotations

from pathlib import Path

from contract.atomic import atomic_write_json
from contract.jsonable import to_jsonable
from contract.manifest import Manifest
from contract.tables import DATASETS, LOCO3DFRONT, PAIRS, REJECTS, ROOM_REJECTS, ROOMS
from loco3dfront import build as loco
from pipelines.build.executor import DatasetSpec, ExecutorConfig, merge_stage_manifests, plan_shards, run_build
from pipelines.build.summary import timed_summary

ROOMS_SPEC = dict(tables={"rooms": ROOMS, "room_rejects": ROOM_REJECTS}, rejects_table="room_rejects")
PAIRS_SPEC = dict(tables={"pairs": PAIRS, "rejects": REJECTS}, stats_columns=dict(DATASETS[LOCO3DFRONT].stats))


def build_loco3dfront(config: loco.LocoBuildConfig, executor: ExecutorConfig = ExecutorConfig(),
                      processes: list[dict] | None = None) -> Manifest:
    """Build (or resume) Loco-3D-FRONT into `config.out`; writes the manifest and `config.json`.
    `processes` gets an entry per shard built (see `run_build`)."""
    motions = loco.motion_items(config)  # before any work: split files may be inconsistent
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "config.json", to_jsonable(config))
    extra = {"raster_resolution": config.raster.resolution, "front": config.front,
             "future": config.future, "humanml3d": config.humanml3d}
    rooms_spec = DatasetSpec(name=LOCO3DFRONT, stage="rooms",
                             extra=extra, **ROOMS_SPEC)
    room_tasks = plan_shards(loco.house_items(config), config.houses_per_shard, LOCO3DFRONT, config)
    rooms = run_build(room_tasks, loco.build_rooms_shard, out, rooms_spec, executor, processes)
    pairs_extra = {**extra, "mirrored_copies_left_out": motions.mirrored_copies, "splits": motions.record,
                   "unlisted_motion_ids": list(motions.unlisted)}
    pairs_spec = DatasetSpec(name=LOCO3DFRONT, stage="pairs", extra=pairs_extra, **PAIRS_SPEC)
    pair_tasks = plan_shards(motions.items, config.motions_per_shard, LOCO3DFRONT, config)
    pairs = run_build(pair_tasks, loco.build_pairs_shard, out, pairs_spec, executor, processes)
    return merge_stage_manifests(out, {"rooms": rooms, "pairs": pairs})


def timed_build(config: loco.LocoBuildConfig, executor: ExecutorConfig, allow_empty: bool = False) -> dict:
    """Build and return the summary (see `pipelines.build.summary.timed_summary`)."""
    return timed_summary(build_loco3dfront, config, executor, ("pairs", "rooms"), allow_empty)
