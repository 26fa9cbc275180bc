"""A build's fingerprint: per table and column, counts and sums that a build of the same inputs on
another machine reproduces within `contract.compare.Tolerances`.

A few kilobytes however large the build, so it can be committed (the tests' builds have one) or
sent along with a dataset: `python -m pipelines fingerprint DATASET --out F.json`, then
`python -m pipelines compare F.json OTHER_DATASET`. Per column it holds the number of values,
of NaNs and infinities, and the sum and absolute sum of the finite values (integers exactly);
for strings, the hash of the sorted texts with numbers and folders masked and the sum of the
printed numbers. It cannot say which row differs: `compare_datasets` on both folders does.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from contract.compare import Tolerances, is_numeric, is_raster, masked_text, printed_numbers, values_and_lengths
from contract.dataset import open_dataset
from contract.parquet import read_table_file
from contract.schema import Column, TableSchema

FORMAT = 1


def _kind(column: Column) -> str:
    if not is_numeric(column.dtype):
        return "text"
    exact = not pa.types.is_floating(column.dtype)
    if is_raster(column):
        return "mask" if exact else "raster"
    return "integer" if exact else "float"


def _numeric_summary(values: np.ndarray, kind: str) -> dict[str, Any]:
    if kind in ("integer", "mask"):
        return {"kind": kind, "values": int(values.size), "sum": int(values.astype(np.int64).sum())}
    finite = values[np.isfinite(values)]
    return {"kind": kind, "values": int(values.size), "nan": int(np.isnan(values).sum()),
            "posinf": int(np.isposinf(values).sum()), "neginf": int(np.isneginf(values).sum()),
            "sum": float(finite.sum()), "abs_sum": float(np.abs(finite).sum())}


def _text_summary(texts: list[str]) -> dict[str, Any]:
    numbers = [number for text in texts for number in printed_numbers(text)]
    digest = hashlib.sha256("\n".join(sorted(masked_text(t) for t in texts)).encode()).hexdigest()
    return {"kind": "text", "values": len(texts), "text_sha256": digest,
            "number_sum": float(sum(value for value, _ in numbers)),
            "number_abs_sum": float(sum(abs(value) for value, _ in numbers)),
            "number_digits": float(sum(unit for _, unit in numbers))}


def table_fingerprint(schema: TableSchema, shards: Iterable[tuple[str, pa.Table]]) -> dict[str, Any]:
    """The fingerprint of one table from its shards (name, rows)."""
    parts: dict[str, list] = {column.name: [] for column in schema.columns}
    rows = {}
    for name, table in shards:
        rows[name] = table.num_rows
        for column in schema.columns:
            array = table.column(column.name).combine_chunks()
            if is_numeric(column.dtype):
                parts[column.name].append(values_and_lengths(array)[0])
            else:
                parts[column.name] += [text for value in array.to_pylist()
                                       for text in (value if isinstance(value, list) else [value]) if text is not None]
    columns = {}
    for column in schema.columns:
        kind, values = _kind(column), parts[column.name]
        columns[column.name] = (_text_summary(values) if kind == "text" else
                                _numeric_summary(np.concatenate(values) if values else np.zeros(0), kind))
    return {"rows": sum(rows.values()), "shards": rows, "columns": columns}


def fingerprint(path: Path) -> dict[str, Any]:
    """The fingerprint of the finished build at `path` (reads it one shard at a time)."""
    dataset = open_dataset(path)
    tables = {schema.name: table_fingerprint(schema, ((shard.path, read_table_file(dataset.root / shard.path, schema))
                                                      for shard in dataset.manifest.files(schema.name)))
              for schema in dataset.contract.tables}
    return {"fingerprint_format": FORMAT, "dataset": dataset.name, "schema_version": dataset.manifest.schema_version,
            "tables": tables}


def _numbers_problem(ref: dict, cand: dict, rows: int, tol: Tolerances) -> str | None:
    """Why two columns' numeric summaries are not the same build, or None."""
    kind, values = ref["kind"], ref["values"]
    if cand["values"] != values:
        return f"{values} values, candidate {cand['values']}"
    if kind in ("integer", "mask"):
        slack = rows * tol.min_cells + tol.mask_fraction * values if kind == "mask" else 0
        return None if abs(cand["sum"] - ref["sum"]) <= slack else f"sum {ref['sum']}, candidate {cand['sum']}"
    counts = ("nan", "posinf", "neginf")
    if kind == "raster":
        cells = rows * tol.min_cells + tol.raster_fraction * values
        counts_ok = all(abs(cand[k] - ref[k]) <= cells for k in counts)
        slack = tol.raster_fraction * ref["abs_sum"] + tol.atol * values
    else:
        counts_ok = all(cand[k] == ref[k] for k in counts)
        slack = tol.atol * values + tol.rtol * ref["abs_sum"]
    if not counts_ok:
        return (f"non-finite values {[ref[k] for k in counts]} (nan, +inf, -inf), "
                f"candidate {[cand[k] for k in counts]}")
    for key in ("sum", "abs_sum"):
        if not abs(cand[key] - ref[key]) <= slack:
            return f"{key} {ref[key]!r}, candidate {cand[key]!r} (allowed difference {slack:.3g})"
    return None


def _texts_problem(ref: dict, cand: dict, tol: Tolerances) -> str | None:
    if cand["values"] != ref["values"] or cand["text_sha256"] != ref["text_sha256"]:
        return f"{ref['values']} texts, candidate {cand['values']}, or other words"
    slack = ref["number_digits"] + tol.atol * ref["values"] + tol.rtol * ref["number_abs_sum"]
    if abs(cand["number_sum"] - ref["number_sum"]) > slack:
        return f"the numbers in the texts sum to {ref['number_sum']!r}, candidate {cand['number_sum']!r}"
    return None


def compare_fingerprints(reference: dict[str, Any], candidate: dict[str, Any],
                         tol: Tolerances = Tolerances()) -> list[str]:
    """Why `candidate` is not the build `reference` fingerprints (empty: the same within `tol`)."""
    head = ("fingerprint_format", "dataset", "schema_version")
    problems = [f"{key} {reference.get(key)!r}, candidate {candidate.get(key)!r}"
                for key in head if reference.get(key) != candidate.get(key)]
    if problems:
        return problems
    for name, ref in reference["tables"].items():
        cand = candidate["tables"].get(name)
        if cand is None or ref["shards"] != cand["shards"]:
            problems.append(f"{name}: shards and rows {ref['shards']}, candidate {cand and cand['shards']}")
            continue
        for column, a in ref["columns"].items():
            b = cand["columns"].get(column)
            if b is None or b["kind"] != a["kind"]:
                problems.append(f"{name}.{column}: a {a['kind']} column, candidate {b and b['kind']}")
                continue
            problem = _texts_problem(a, b, tol) if a["kind"] == "text" else _numbers_problem(a, b, ref["rows"], tol)
            if problem:
                problems.append(f"{name}.{column}: {problem}")
    return problems
