"""Generic dataset build executor: shard plan, local process pool or Ray, resume, manifest.

A dataset package exposes a module-level, picklable shard function `build_shard(task)` that
reads only `task.split`, `task.index`, `task.count`, `task.item_ids` and `task.config` (it never
imports `pipelines`) and returns plain data::

    {"tables": {"pairs": pa.Table | {column: values} | [{column: value}], "rejects": ...},  # item-id order
     "counts": {"kept": 12, "rejected": 3},                              # optional counters
     "stats":  {"features": (count, mean, M2)}}                          # optional partial stats

A table may also be an iterator (a generator) of rows or of row batches: it is written a row
group at a time as it is consumed, before the other tables, counts and stats are read, so a
shard never holds all its rows and the generator may fill the rejects list and the counters
it returned beside it.
Bad items must become rows of the rejects table (with a `reason` column), never exceptions.
The executor validates the output against the dataset's schemas, writes every table file and
then the completion marker from inside the worker (so on a multi-node Ray cluster `out_dir` must
be on a shared file system), and assembles `manifest.json` once all shards are complete.
The same `execute_shard` runs inline (workers=1), in a process pool, or as Ray tasks, and
outputs are byte-identical whichever runs it. Each marker records where its shard was built
(`built_on`: the host, and the Ray node when it is not the build's own node) and by which
process (`process`: its pid, its peak RSS at the end of the shard, the shard's seconds), which
is provenance, not content: the plan, the manifest and the table files never depend on it.

On Ray, a shard whose worker process or node dies (a system failure: the node was killed or
lost, the worker crashed or was killed for memory) is resubmitted, up to `node_retries` times,
and runs on a node that is still alive; an exception raised by the shard itself is reported
once as that shard's failure and never retried. Table files are written to a temporary name
and renamed, and the marker comes last, so a shard cut off half-way is never taken for complete.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import multiprocessing
import os
import socket
import time
import traceback
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Literal, Mapping, Sequence

import pyarrow as pa
import pyarrow.parquet as pq

from contract.atomic import atomic_write_json, remove_stale_tmp
from contract.jsonable import canonical_json, config_hash, to_jsonable
from contract.manifest import (
    MANIFEST_NAME,
    Manifest,
    NormStats,
    ShardFile,
    manifest_name,
    shard_relpath,
    shard_stem,
    write_manifest,
)
from contract.parquet import TableFileWriter
from contract.schema import SCHEMA_VERSION, TableSchema
from contract.tables import StatsColumn
from motion.skeleton import JOINT_NAMES
from pipelines.build.markers import ShardMarker, TableFile, marker_dir, read_valid_marker, write_marker
from pipelines.build.memory import peak_rss_bytes
from pipelines.build.stats import RunningStats, file_stats, merge_all
from pipelines.progress import ShardProgress

log = logging.getLogger(__name__)

PLAN_NAME = "_plan.json"
MOTION_FPS = 20


@dataclass(frozen=True)
class ShardTask:
    """What a shard function receives: one split's slice of sorted item ids plus the config."""

    dataset: str
    split: str
    index: int
    count: int
    item_ids: tuple[str, ...]
    config: Any

    @property
    def name(self) -> str:
        """`<split>-<index:05d>-of-<count:05d>`."""
        return shard_stem(self.split, self.index, self.count)


@dataclass(frozen=True)
class ShardResult:
    """A shard function's output, validated: tables by name, counters, partial statistics."""

    tables: dict[str, Any]
    counts: dict[str, int] = field(default_factory=dict)
    stats: dict[str, RunningStats] = field(default_factory=dict)

    @classmethod
    def from_output(cls, output: Any, where: str, read_counts: bool = True) -> ShardResult:
        """Wrap the plain dict a shard function returns; ValueError naming `where` if malformed.
        With `read_counts` False only the tables are taken (counts and stats come later)."""
        if isinstance(output, ShardResult):
            return output
        if not isinstance(output, Mapping) or not set(output) <= {"tables", "counts", "stats"}:
            raise ValueError(f"{where}: a shard function must return a dict with keys tables/counts/stats")
        if not isinstance(output.get("tables", {}), Mapping):
            raise ValueError(f"{where}: a shard function's tables must be a dict of table name -> rows")
        if not read_counts:
            return cls(tables=dict(output.get("tables", {})))
        try:
            counts = {str(k): int(v) for k, v in dict(output.get("counts", {})).items()}
            stats = {str(k): RunningStats.coerce(v) for k, v in dict(output.get("stats", {})).items()}
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: malformed counts or stats: {exc}") from exc
        return cls(tables=dict(output.get("tables", {})), counts=counts, stats=stats)


@dataclass(frozen=True)
class DatasetSpec:
    """What a dataset declares to the executor.

    Args:
        name: dataset name (must equal every task's `dataset`).
        tables: the contract's schemas of the tables this build (stage) writes, by name; each
            is written identically for every shard.
        schema_version: the contract version recorded in every file and the manifest.
        fps, joint_names: motion frame rate and joint order recorded in the manifest.
        stats_columns: stats computed by the executor from written tables when the shard
            function does not return that name itself.
        stats_split: the only split whose shards contribute statistics.
        rejects_table: table whose `reason_column` is counted into the manifest's `rejects`.
        extra: more JSON data for the manifest (e.g. text-encoder name, floor-map resolution).
        stage: for a dataset built in several stages into one directory (e.g. rooms, then the
            pairs that read them): the stage's name, which keeps its plan and markers apart.
            `run_build` then leaves `manifest.json` alone; `merge_stage_manifests` writes it.
    """

    name: str
    tables: Mapping[str, TableSchema]
    schema_version: str = SCHEMA_VERSION
    fps: float = MOTION_FPS
    joint_names: tuple[str, ...] = JOINT_NAMES
    stats_columns: Mapping[str, StatsColumn] = field(default_factory=dict)
    stats_split: str = "train"
    rejects_table: str | None = "rejects"
    reason_column: str = "reason"
    extra: Mapping[str, Any] = field(default_factory=dict)
    stage: str = ""

    @property
    def plan_name(self) -> str:
        return f"_plan.{self.stage}.json" if self.stage else PLAN_NAME

    def __post_init__(self) -> None:
        for name, table in self.tables.items():
            if (table.dataset, table.name) != (self.name, name):
                raise ValueError(f"{self.name}: table {name!r} has the schema of {table.dataset}.{table.name}")
        for name, col in self.stats_columns.items():
            if col.table not in self.tables or col.column not in self.tables[col.table].names:
                raise ValueError(f"{self.name}: stats {name!r} names unknown column {col.table}.{col.column}")
        if self.rejects_table is not None:
            schema = self.tables.get(self.rejects_table)
            if schema is None or self.reason_column not in schema.names:
                raise ValueError(
                    f"{self.name}: rejects table {self.rejects_table!r} with column {self.reason_column!r} "
                    "not among the tables (set rejects_table=None if the dataset has none)"
                )

    def arrow_schemas(self) -> dict[str, pa.Schema]:
        """Each table's Arrow schema as written (version, doc and shape metadata included)."""
        return {name: table.arrow(self.schema_version) for name, table in sorted(self.tables.items())}


@dataclass(frozen=True)
class ExecutorConfig:
    """How to run a build.

    Args:
        backend: "local" (inline for workers=1, else a process pool) or "ray".
        workers: processes (local) or CPUs for a Ray cluster this call starts.
        address: Ray cluster address ("HEAD:6379", "auto", "ray://HEAD:10001"); None starts a
            local one.
        node_retries: Ray: times a shard is resubmitted after its worker process or node died
            (a shard's own exception is never retried).
        start_method: multiprocessing context of the local pool ("spawn" or "forkserver").
        overwrite: discard an existing build in the output directory instead of resuming.
        progress: show the tqdm bar.
    """

    backend: Literal["local", "ray"] = "local"
    workers: int = 1
    address: str | None = None
    node_retries: int = 3
    start_method: Literal["spawn", "forkserver"] = "spawn"
    overwrite: bool = False
    progress: bool = True

    def __post_init__(self) -> None:
        if self.backend not in ("local", "ray"):
            raise ValueError(f"unknown backend {self.backend!r} (local or ray)")
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        if self.node_retries < 0:
            raise ValueError(f"node_retries must be >= 0, got {self.node_retries}")


@dataclass(frozen=True)
class ShardFailure:
    shard: str
    error: str
    traceback: str


class BuildError(RuntimeError):
    """Some shards failed; the others are complete on disk and a rerun resumes."""

    def __init__(self, failures: Sequence[ShardFailure]) -> None:
        self.failures = list(failures)
        lines = "\n".join(f"  {f.shard}: {f.error}" for f in self.failures)
        super().__init__(f"{len(self.failures)} shard(s) failed (rerun to retry only these):\n{lines}")


class PlanChangedError(RuntimeError):
    """The output directory holds a build of a different plan."""


def plan_shards(
    items_by_split: Mapping[str, Sequence[str]], items_per_shard: int, dataset: str, config: Any
) -> list[ShardTask]:
    """Split each split's sorted item ids into consecutive shards of at most `items_per_shard`.

    Splits come out in name order; an empty split still gets one (empty) shard so that every
    table exists for it. Item ids must be unique across all splits.
    """
    if items_per_shard < 1:
        raise ValueError(f"items_per_shard must be >= 1, got {items_per_shard}")
    seen: dict[str, str] = {}
    tasks = []
    for split in sorted(items_by_split):
        ids = sorted(items_by_split[split])
        for item in ids:
            if item in seen:
                raise ValueError(f"item id {item!r} appears twice (splits {seen[item]!r} and {split!r})")
            seen[item] = split
        count = max(1, math.ceil(len(ids) / items_per_shard))
        for index in range(count):
            chunk = tuple(ids[index * items_per_shard : (index + 1) * items_per_shard])
            tasks.append(ShardTask(dataset, split, index, count, chunk, config))
    return tasks


@dataclass(frozen=True)
class _ShardJob:
    task: ShardTask
    shard_fn: Callable[[ShardTask], Any]
    out_dir: str
    spec: DatasetSpec
    plan_hash: str


def execute_shard(job: _ShardJob, built_on: Mapping[str, str] | None = None) -> ShardMarker:
    """Run one shard function, write its tables and then its marker; the unit every backend runs.

    Tables are written a row group at a time (`contract.parquet.TableFileWriter`); a table the
    shard function gives as an iterator is written as it is consumed, before the other tables,
    and `counts` and `stats` are read only after that, so the shard function may fill them
    while it yields rows. `built_on` is recorded in the marker (default: this host's name),
    with this process's id, its peak RSS so far and the shard's seconds."""
    task, spec = job.task, job.spec
    where = f"{spec.name} shard {task.name}"
    start = time.perf_counter()
    output = job.shard_fn(task)
    tables = ShardResult.from_output(output, where, read_counts=False).tables
    unknown = sorted(set(tables) - set(spec.tables))
    if unknown:
        raise ValueError(f"{where}: returned unknown tables {unknown} (schemas: {sorted(spec.tables)})")
    files = {}
    for name in sorted(spec.tables, key=lambda n: not isinstance(tables.get(n), Iterator)):
        relpath = shard_relpath(name, task.split, task.index, task.count)
        files[name] = _write_table(Path(job.out_dir), relpath, tables.get(name), spec.tables[name],
                                   f"{where} table {name!r}")
    result = ShardResult.from_output(output, where)
    rejects: dict[str, int] = {}
    if spec.rejects_table is not None:
        path = Path(job.out_dir) / files[spec.rejects_table].path
        reasons = pq.read_table(path, columns=[spec.reason_column]).column(spec.reason_column).to_pylist()
        rejects = {str(k): v for k, v in Counter(reasons).items()}
    marker = ShardMarker(
        plan_hash=job.plan_hash,
        split=task.split,
        index=task.index,
        count=task.count,
        num_items=len(task.item_ids),
        tables=dict(sorted(files.items())),
        counts=result.counts,
        rejects=rejects,
        stats=_shard_stats(result, files, job, where) if task.split == spec.stats_split else {},
        built_on=dict(built_on) if built_on is not None else {"host": socket.gethostname()},
        process={"pid": os.getpid(), "peak_rss_bytes": peak_rss_bytes(),
                 "seconds": round(time.perf_counter() - start, 3)},
    )
    write_marker(Path(job.out_dir), marker, spec.stage)
    return marker


def _write_table(out_dir: Path, relpath: str, data: Any, schema: TableSchema, where: str) -> TableFile:
    """One table file of a shard: `data` as `conform_table` takes it, or an iterator of rows
    (`{column: value}`) or of row batches (lists of rows, Tables)."""
    with TableFileWriter(out_dir / relpath, schema, where) as writer:
        if isinstance(data, Iterator):
            for item in data:
                if isinstance(item, Mapping):
                    writer.write_row(item)
                else:
                    writer.write(item)
        else:
            writer.write(data)
    return TableFile(relpath, writer.rows, writer.sha256)


def _shard_stats(result: ShardResult, files: Mapping[str, TableFile], job: _ShardJob, where: str
                 ) -> dict[str, RunningStats]:
    stats = dict(result.stats)
    for name, col in job.spec.stats_columns.items():
        if name not in stats:
            stats[name] = file_stats(Path(job.out_dir) / files[col.table].path, col.column, col.dim)
        elif stats[name].dim != col.dim:
            raise ValueError(f"{where}: stats {name!r} has dim {stats[name].dim}, spec says {col.dim}")
    return stats


def _plan_record(tasks: Sequence[ShardTask], spec: DatasetSpec) -> dict[str, Any]:
    """Everything that determines the build's bytes, hashed; plus readable parts for messages."""
    schemas = {t: s.to_string(show_schema_metadata=True, show_field_metadata=True) for t, s in spec.arrow_schemas().items()}
    content = {
        "dataset": spec.name,
        "config": tasks[0].config,
        "schemas": schemas,
        "shards": [[t.split, t.index, t.count, list(t.item_ids)] for t in tasks],
        "spec": {
            "fps": spec.fps, "joint_names": spec.joint_names, "stats_split": spec.stats_split,
            "stats_columns": spec.stats_columns, "rejects": [spec.rejects_table, spec.reason_column],
            "extra": spec.extra,
        },
    }
    shard_counts = Counter(t.split for t in tasks)
    return {
        "plan_hash": hashlib.sha256(canonical_json(content).encode()).hexdigest(),
        "config_hash": config_hash(tasks[0].config),
        "num_shards": dict(sorted(shard_counts.items())),
        "tables": sorted(spec.tables),
    }


def _describe_change(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    changes = [
        f"{key} {old.get(key)} -> {new[key]}" for key in ("num_shards", "config_hash", "tables") if old.get(key) != new[key]
    ]
    return "; ".join(changes) or "item ids, schemas or dataset spec differ"


def _clear_build(out_dir: Path, tables: Sequence[str], spec: DatasetSpec) -> None:
    """Remove only the files a build (stage) writes (never the whole directory)."""
    for name in (MANIFEST_NAME, manifest_name(spec.stage), spec.plan_name):
        (out_dir / name).unlink(missing_ok=True)
    for directory in [marker_dir(out_dir, spec.stage), *(out_dir / t for t in tables)]:
        if not directory.is_dir():
            continue
        for path in [*directory.glob("*-of-*.json"), *directory.glob("*-of-*.parquet")]:
            path.unlink()
        if not any(directory.iterdir()):
            directory.rmdir()


def _prepare_out_dir(out_dir: Path, record: Mapping[str, Any], spec: DatasetSpec, overwrite: bool) -> None:
    plan_path = out_dir / spec.plan_name
    old = json.loads(plan_path.read_text()) if plan_path.is_file() else None
    if old is None and any(marker_dir(out_dir, spec.stage).glob("*-of-*.json")):
        old = {"plan_hash": None, "tables": record["tables"]}
    if old is not None and overwrite:
        _clear_build(out_dir, sorted({*old.get("tables", []), *record["tables"]}), spec)
    elif old is not None and old["plan_hash"] != record["plan_hash"]:
        raise PlanChangedError(
            f"{out_dir} holds a build of a different plan ({_describe_change(old, record)}); "
            "use another output directory or overwrite=True to discard it"
        )
    removed = remove_stale_tmp(out_dir) if out_dir.is_dir() else 0
    if removed:
        log.info("%s: removed %d stale temporary file(s)", out_dir, removed)
    atomic_write_json(plan_path, record)


Outcome = tuple[_ShardJob, ShardMarker | ShardFailure]


def _failure(job: _ShardJob, exc: BaseException, trace: str | None = None) -> ShardFailure:
    text = trace if trace is not None else "".join(traceback.format_exception(exc))
    return ShardFailure(job.task.name, f"{type(exc).__name__}: {exc}", text)


def _run_local(jobs: Sequence[_ShardJob], config: ExecutorConfig) -> Iterator[Outcome]:
    if config.workers == 1:
        for job in jobs:
            try:
                yield job, execute_shard(job)
            except Exception as exc:  # noqa: BLE001 - reported per shard, raised as BuildError
                yield job, _failure(job, exc)
        return
    context = multiprocessing.get_context(config.start_method)
    with ProcessPoolExecutor(max_workers=min(config.workers, len(jobs)), mp_context=context) as pool:
        futures = {pool.submit(execute_shard, job): job for job in jobs}
        for future in as_completed(futures):
            # A pool exception carries the worker's traceback as its __cause__.
            error = future.exception()
            job = futures[future]
            yield job, _failure(job, error) if error is not None else future.result()


def _execute_on_ray(job: _ShardJob, build_node_id: str) -> ShardMarker:
    """`execute_shard` as a Ray task, recording the Ray node unless it is the build's own node
    (so that a one-node Ray build writes the same markers as a local one)."""
    import ray

    built_on = {"host": socket.gethostname()}
    node_id = ray.get_runtime_context().get_node_id()
    if node_id != build_node_id:
        built_on.update(ray_node_id=node_id, node_ip=ray.util.get_node_ip_address())
    return execute_shard(job, built_on)


def _ray_system_failures() -> tuple[type[BaseException], ...]:
    """What Ray raises for a task whose worker process or node died: worth running again elsewhere."""
    import ray.exceptions as rex

    names = ("WorkerCrashedError", "NodeDiedError", "ObjectLostError", "OutOfMemoryError")
    return tuple(getattr(rex, name) for name in names if hasattr(rex, name))


def _run_ray(jobs: Sequence[_ShardJob], config: ExecutorConfig) -> Iterator[Outcome]:
    import ray

    started = not ray.is_initialized()
    if started:
        # Connecting to an existing cluster forbids num_cpus; a local one gets `workers` CPUs.
        num_cpus = None if config.address else config.workers
        ray.init(address=config.address, num_cpus=num_cpus, include_dashboard=False)
    try:
        # Ray's own retries are off: a lost shard is resubmitted here, counted and logged.
        remote = ray.remote(num_cpus=1, max_retries=0)(_execute_on_ray)
        build_node_id = ray.get_runtime_context().get_node_id()
        retryable = _ray_system_failures()
        by_ref: dict[Any, _ShardJob] = {}
        losses: Counter[str] = Counter()

        def submit(job: _ShardJob) -> Any:
            ref = remote.remote(job, build_node_id)
            by_ref[ref] = job
            return ref

        pending = [submit(job) for job in jobs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                job = by_ref.pop(ref)
                try:
                    marker = ray.get(ref)
                except ray.exceptions.RayTaskError as exc:
                    # The shard's own exception (str(exc) holds the worker's traceback): not retried.
                    yield job, _failure(job, exc.cause or exc, str(exc))
                    continue
                except retryable as exc:
                    losses[job.task.name] += 1
                    if losses[job.task.name] <= config.node_retries:
                        log.warning("%s shard %s lost its worker or node (%s); resubmitting (%d of %d)",
                                    job.spec.name, job.task.name, type(exc).__name__,
                                    losses[job.task.name], config.node_retries)
                        pending.append(submit(job))
                    else:
                        lost = losses[job.task.name]
                        yield job, _failure(job, RuntimeError(
                            f"lost its worker or node {lost} time(s), more than node_retries={config.node_retries} "
                            f"allows; last: {type(exc).__name__}: {exc}"))
                    continue
                except Exception as exc:  # noqa: BLE001 - any other Ray error, reported per shard
                    yield job, _failure(job, exc)
                    continue
                yield job, marker
        if losses and jobs:
            # A task cut off mid-write leaves a temporary beside a table file; no task runs now.
            removed = remove_stale_tmp(Path(jobs[0].out_dir))
            if removed:
                log.info("%s: removed %d temporary file(s) left by lost shards", jobs[0].spec.name, removed)
    finally:
        if started:
            ray.shutdown()


def _assemble_manifest(
    tasks: Sequence[ShardTask], markers: Mapping[str, ShardMarker], spec: DatasetSpec, record: Mapping[str, Any]
) -> Manifest:
    ordered = [markers[t.name] for t in tasks]
    tables: dict[str, list[ShardFile]] = {name: [] for name in sorted(spec.tables)}
    rejects: dict[str, Counter[str]] = {}
    counts: dict[str, Counter[str]] = {}
    for m in ordered:
        for name, f in m.tables.items():
            tables[name].append(ShardFile(f.path, m.split, m.index, m.count, f.rows, f.sha256))
        rejects.setdefault(m.split, Counter()).update(m.rejects)
        counts.setdefault(m.split, Counter()).update(m.counts)
    stats = {}
    for name in sorted({k for m in ordered for k in m.stats}):
        merged = merge_all(m.stats[name] for m in ordered if name in m.stats)
        if merged is None or merged.count == 0:
            log.warning("%s: no %s samples in split %r; stats %r omitted", spec.name, name, spec.stats_split, name)
            continue
        stats[name] = NormStats(merged.count, merged.mean, merged.std())
    return Manifest(
        dataset=spec.name,
        schema_version=spec.schema_version,
        fps=spec.fps,
        joint_names=tuple(spec.joint_names),
        tables=tables,
        field_docs={name: table.docs for name, table in sorted(spec.tables.items())},
        stats=stats,
        rejects={s: dict(sorted(c.items())) for s, c in sorted(rejects.items())},
        counts={s: dict(sorted(c.items())) for s, c in sorted(counts.items())},
        config=to_jsonable(tasks[0].config),
        config_hash=record["config_hash"],
        plan_hash=record["plan_hash"],
        extra=dict(spec.extra),
    )


def run_build(
    tasks: Sequence[ShardTask],
    shard_fn: Callable[[ShardTask], Any],
    out_dir: Path,
    spec: DatasetSpec,
    config: ExecutorConfig = ExecutorConfig(),
    processes: list[dict[str, Any]] | None = None,
) -> Manifest:
    """Build (or resume) every shard of `tasks` into `out_dir`, then write `manifest.json` (for a
    stage: `_manifest.<stage>.json`, which later stages read; `merge_stage_manifests` writes the
    dataset's).

    Complete shards (valid marker, unchanged file hashes) are skipped. A shard whose task raises
    is logged and the rest still run; then BuildError lists the failed shards. `processes`, when
    given, gets one entry per shard built by this call: the shard, the stage, where it ran and
    the marker's `process` (pid, peak RSS so far, seconds).

    Raises:
        PlanChangedError: `out_dir` holds another plan's build and `config.overwrite` is False.
        BuildError: one or more shards failed.
    """
    if not tasks:
        raise ValueError("no shard tasks to build")
    _check_tasks(tasks, spec)
    out_dir = Path(out_dir).resolve()  # workers (Ray ones too) may run from another cwd
    record = _plan_record(tasks, spec)
    _prepare_out_dir(out_dir, record, spec, config.overwrite)
    markers: dict[str, ShardMarker] = {}
    for task in tasks:
        marker = read_valid_marker(
            out_dir, task.split, task.index, task.count, record["plan_hash"], spec.stage
        )
        if marker is not None:
            markers[task.name] = marker
    jobs = [
        _ShardJob(task, shard_fn, str(out_dir), spec, record["plan_hash"])
        for task in tasks
        if task.name not in markers
    ]
    if jobs:
        for name in {MANIFEST_NAME, manifest_name(spec.stage)}:
            (out_dir / name).unlink(missing_ok=True)
        log.info("%s: %d of %d shards to build", spec.name, len(jobs), len(tasks))
    failures = []
    built: Counter[str] = Counter()
    backend = _run_ray if config.backend == "ray" else _run_local
    with ShardProgress(len(tasks), len(markers), spec.name, config.progress) as progress:
        for job, outcome in backend(jobs, config) if jobs else ():
            if isinstance(outcome, ShardFailure):
                log.error("%s shard %s failed:\n%s", spec.name, outcome.shard, outcome.traceback)
                failures.append(outcome)
            else:
                markers[job.task.name] = outcome
                built[_where(outcome.built_on)] += 1
                if processes is not None:
                    processes.append({"shard": job.task.name, "stage": spec.stage, **outcome.built_on,
                                      **outcome.process})
                progress.shard_done(outcome.num_items)
    if built:
        log.info("%s: built %d shard(s) on %s", spec.name, sum(built.values()),
                 ", ".join(f"{where} ({n})" for where, n in sorted(built.items())))
    if failures:
        raise BuildError(sorted(failures, key=lambda f: f.shard))
    manifest = _assemble_manifest(tasks, markers, spec, record)
    write_manifest(out_dir, manifest, spec.stage)
    return manifest


def merge_stage_manifests(out_dir: Path, stages: Mapping[str, Manifest]) -> Manifest:
    """One `manifest.json` for a dataset built in stages (stage name -> its `run_build` result).

    Tables, statistics, rejects and counts are united; the config holds each stage's config.
    """
    manifests = list(stages.values())
    first = manifests[0]
    for m in manifests[1:]:
        if (m.dataset, m.schema_version, m.fps, m.joint_names) != (
            first.dataset, first.schema_version, first.fps, first.joint_names
        ):
            raise ValueError(f"stages of {first.dataset!r} disagree on dataset, schema, fps or joints")
    tables = {t: f for m in manifests for t, f in m.tables.items()}
    if sum(len(m.tables) for m in manifests) != len(tables):
        raise ValueError("two stages write the same table")
    rejects: dict[str, Counter[str]] = {}
    counts: dict[str, Counter[str]] = {}
    for m in manifests:
        for split, c in m.rejects.items():
            rejects.setdefault(split, Counter()).update(c)
        for split, c in m.counts.items():
            counts.setdefault(split, Counter()).update(c)
    configs = {name: m.config for name, m in stages.items()}
    merged = Manifest(
        dataset=first.dataset,
        schema_version=first.schema_version,
        fps=first.fps,
        joint_names=first.joint_names,
        tables=dict(sorted(tables.items())),
        field_docs={t: d for m in manifests for t, d in sorted(m.field_docs.items())},
        stats={k: v for m in manifests for k, v in m.stats.items()},
        rejects={s: dict(sorted(c.items())) for s, c in sorted(rejects.items())},
        counts={s: dict(sorted(c.items())) for s, c in sorted(counts.items())},
        config=configs,
        config_hash=config_hash(configs),
        plan_hash=hashlib.sha256("".join(m.plan_hash for m in manifests).encode()).hexdigest(),
        extra={k: v for m in manifests for k, v in m.extra.items()},
    )
    write_manifest(Path(out_dir), merged)
    return merged


def _where(built_on: Mapping[str, str]) -> str:
    """`host` or `host/ray-node-id-prefix` for messages."""
    host = built_on.get("host", "?")
    return f"{host}/{built_on['ray_node_id'][:8]}" if "ray_node_id" in built_on else host


def _check_tasks(tasks: Sequence[ShardTask], spec: DatasetSpec) -> None:
    names = [t.name for t in tasks]
    if len(set(names)) != len(names):
        raise ValueError("shard tasks repeat a (split, index, count)")
    if {t.dataset for t in tasks} != {spec.name}:
        raise ValueError(f"tasks' datasets {sorted({t.dataset for t in tasks})} != spec name {spec.name!r}")
    if len({config_hash(t.config) for t in tasks}) != 1:
        raise ValueError("all shard tasks of one build must share one config")
