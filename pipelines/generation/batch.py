"""`python -m pipelines generate-batch`: `generate` over the rows of a CSV or JSON table, on the
dataset executor (inline, a local process pool, or Ray), resumable.

A row's columns are `generate`'s option names with underscores (front, future, room, target,
start, nav_text, interact_text, seed, path, blend, nav_goal_weight, ...) and an optional `id`; a
column a row leaves out (or leaves empty) takes the command line's value. Row N is the N-th data
row (a CSV's line N + 1). Every row is checked (scene, seat, start, texts, path) before any model
loads; a bad row stops the batch, or with --skip-bad-rows becomes a `skipped` summary line.

    DIR/<id>/           what `generate` writes (id: the `id` column, else the row number)
    DIR/summary.csv     one line per input row: id, row, status (done, failed, skipped), reason,
    DIR/summary.json    resumed, num_frames, seconds.<stage>, metrics.<stage>.<metric>
    DIR/config.json     the resolved BatchConfig and every row's GenerateConfig

One executor shard per row: a rerun skips a row whose completion marker is valid and whose folder
holds report.json (written last), and redoes the others. Models are loaded once per worker
process. A row's seed is the `seed` column, else drawn from (--seed, row id).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import pandas as pd
import pyarrow as pa

from contract.atomic import atomic_write_json
from contract.jsonable import to_jsonable
from contract.schema import Column, TableSchema
from motion.seeding import item_seed_sequence
from pipelines.build.executor import BuildError, DatasetSpec, ExecutorConfig, ShardTask, plan_shards, run_build
from pipelines.build.markers import marker_path
from pipelines.checks import UsageError, input_file
from pipelines.generation.run import GenerateConfig, Models, check_inputs, generate, load_models

SPLIT = "rows"
TABLE = "_rows"
RESERVED = {TABLE, "_complete", "summary.csv", "summary.json", "config.json", "manifest.json"}
SPEC = DatasetSpec("generate-batch", {TABLE: TableSchema("generate-batch", TABLE, "one generated row", (
    Column("id", pa.string(), "the row id: its folder is DIR/<id>/"),
    Column("num_frames", pa.int32(), "frames of the generated motion"),
))}, rejects_table=None)


@dataclass
class BatchConfig:
    """A batch of `generate` rows.

    Args:
        rows: CSV, or JSON list of objects, of generate rows (see the command's description).
        out: output folder: one folder per row, summary.csv/.json, config.json.
        backend: local (inline for one worker, else a process pool) or ray.
        workers: local processes, or the CPUs of a Ray instance this command starts.
        address: Ray cluster to run the rows on ("HEAD:6379", "auto"); the output folder must
            be on a file system every node mounts. None starts a local Ray instance.
        node_retries: Ray: times a row is resubmitted after its worker process or node died.
        skip_bad_rows: a row that fails the checks is a `skipped` summary line instead of an error.
        overwrite: discard a previous batch of other rows in `out` instead of refusing to resume.
    """

    rows: Path
    out: Path
    backend: Literal["local", "ray"] = "local"
    workers: int = 1
    address: str | None = None
    node_retries: int = 3
    skip_bad_rows: bool = False
    overwrite: bool = False


@dataclass
class Row:
    """One input row: its number, its id, and its config or the reason it was refused."""

    number: int
    id: str
    config: GenerateConfig | None = None
    problem: str = ""


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a CSV (strings) or a JSON list of objects."""
    input_file("--rows", path, "CSV or JSON rows")
    if path.suffix.lower() == ".csv":
        with path.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        extra = [number for number, row in enumerate(rows, start=1) if None in row]
        if extra:
            raise UsageError(f"--rows {path}: row {extra[0]} has more cells than the header")
        return rows
    if path.suffix.lower() == ".json":
        try:
            rows = json.loads(path.read_text())
        except json.JSONDecodeError as error:
            raise UsageError(f"--rows {path}: not JSON ({error})") from error
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise UsageError(f"--rows {path}: JSON rows must be a list of objects")
        return rows
    raise UsageError(f"--rows {path}: must end in .csv or .json")


def row_seed(global_seed: int, row_id: str) -> int:
    """The noise seed of a row without a `seed` column."""
    return int(item_seed_sequence(global_seed, row_id).generate_state(1)[0] & 0x7FFFFFFF)


def _value(name: str, value: Any) -> Any:
    hint = typing.get_type_hints(GenerateConfig)[name]
    type_ = next((t for t in typing.get_args(hint) if t is not type(None)), hint)  # `X | None` -> X
    if type_ is bool and isinstance(value, str):
        if value.strip().lower() not in ("true", "false", "1", "0", "yes", "no"):
            raise ValueError(f"{name} {value!r}: not a boolean")
        return value.strip().lower() in ("true", "1", "yes")
    try:
        return type_(value)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} {value!r}: not a {type_.__name__}") from error


def _row_config(values: dict[str, Any], defaults: dict[str, Any], out: Path) -> GenerateConfig:
    fields = {f.name: f for f in dataclasses.fields(GenerateConfig)}
    unknown = sorted(name for name in values if name == "out" or name not in {*fields, "id"})
    if unknown:
        raise ValueError(f"unknown column(s) {unknown} (columns are generate's options, and id)")
    given = {k: _value(k, v) for k, v in values.items() if k != "id" and v not in ("", None)}
    merged = {**defaults, **given, "out": out}
    if "seed" not in given:
        merged["seed"] = row_seed(merged.get("seed", fields["seed"].default), out.name)
    texts = () if merged.get("plan") else ("nav_text", "interact_text")  # a plan's steps may carry them
    missing = [name for name, f in fields.items() if name != "out" and merged.get(name) is None
               and (f.default is dataclasses.MISSING or name in texts)]
    if missing:
        raise ValueError(f"no {', '.join(missing)} (neither a column nor an option)")
    return GenerateConfig(**merged)


def check_rows(cfg: BatchConfig, defaults: dict[str, Any]) -> list[Row]:
    """Every row parsed and checked by `generate`'s checks (no model loaded); a `UsageError`
    listing each bad row, unless `cfg.skip_bad_rows` (then they come back with their problem)."""
    rows = []
    seen: dict[str, int] = {}
    for number, values in enumerate(read_rows(Path(cfg.rows)), start=1):
        row = Row(number, str(number if values.get("id") in (None, "") else values["id"]).strip())
        try:
            if row.id in RESERVED or row.id.startswith(".") or "/" in row.id or "\\" in row.id or not row.id:
                raise ValueError(f"id {row.id!r} cannot name a folder of the batch")
            if row.id in seen:
                raise ValueError(f"id {row.id!r} repeats row {seen[row.id]}")
            seen[row.id] = number
            row.config = _row_config(values, defaults, Path(cfg.out) / row.id)
            check_inputs(row.config)
        except (UsageError, ValueError) as error:
            row.config, row.problem = None, str(error)
        rows.append(row)
    bad = [f"{cfg.rows}: row {r.number} (id {r.id}): {r.problem}" for r in rows if r.problem]
    if bad and not cfg.skip_bad_rows:
        raise UsageError("; ".join(bad))
    if all(r.problem for r in rows):
        raise UsageError(f"--rows {cfg.rows}: no row to generate" + (f" ({len(bad)} skipped)" if bad else ""))
    return rows


@functools.lru_cache(maxsize=2)
def _loaded(checkpoints: tuple[tuple[str, Path], ...]) -> Models:
    return load_models(dict(checkpoints))


def _cached_models(checkpoints: dict[str, Path]) -> Models:
    """The models of these checkpoints, loaded once per process."""
    return _loaded(tuple(sorted(checkpoints.items())))


def build_shard(task: ShardTask) -> dict:
    """The executor's shard function: generate each row of the shard (`task.config`: id -> config)."""
    rows = []
    for row_id in task.item_ids:
        report = generate(task.config[row_id], load=_cached_models)
        rows.append({"id": row_id, "num_frames": report["num_frames"]})
    return {"tables": {TABLE: rows}}


def _summary_line(row: Row, failures: dict[str, str], resumed: set[str]) -> dict[str, Any]:
    line: dict[str, Any] = {"id": row.id, "row": row.number}
    if row.problem:
        return {**line, "status": "skipped", "reason": row.problem}
    if row.id in failures:
        return {**line, "status": "failed", "reason": failures[row.id]}
    report = json.loads((Path(row.config.out) / "report.json").read_text())
    return {**line, "status": "done", "reason": "", "resumed": row.id in resumed, "num_frames": report["num_frames"],
            "seconds": report["seconds"], "metrics": report["metrics"]}


def run_batch(cfg: BatchConfig, defaults: dict[str, Any]) -> list[dict[str, Any]]:
    """Check every row, generate the good ones on the executor, write the summary; returns its lines."""
    rows = check_rows(cfg, defaults)
    good = {r.id: r.config for r in rows if r.config is not None}
    out = Path(cfg.out)
    tasks = plan_shards({SPLIT: list(good)}, 1, SPEC.name, good)
    for task in tasks:  # a folder without its report was left half-written: redo it
        if not (out / task.item_ids[0] / "report.json").is_file():
            marker_path(out, task.split, task.index, task.count).unlink(missing_ok=True)
    resumed = set() if cfg.overwrite else {
        t.item_ids[0] for t in tasks if marker_path(out, t.split, t.index, t.count).is_file()}
    failures: dict[str, str] = {}
    try:
        executor = ExecutorConfig(cfg.backend, cfg.workers, cfg.address, cfg.node_retries, overwrite=cfg.overwrite)
        run_build(tasks, build_shard, out, SPEC, executor)
    except BuildError as error:
        by_name = {t.name: t.item_ids[0] for t in tasks}
        failures = {by_name[f.shard]: f.error for f in error.failures}
    atomic_write_json(out / "config.json", to_jsonable({"batch": cfg, "defaults": defaults, "rows": good}))
    lines = [_summary_line(r, failures, resumed) for r in rows]
    atomic_write_json(out / "summary.json", lines)
    pd.json_normalize(lines).to_csv(out / "summary.csv", index=False)
    return lines
