"""Two builds of one dataset compared within stated tolerances.

Same seed, same lock (`constraints.txt`) and same machine give the same bytes: the manifests'
shard hashes agree. On another CPU the libraries take other kernels (OpenBLAS picks one per CPU
for numpy's matrix products, torch one per instruction set), so floats differ in their last bits,
and a mesh vertex that lands on a cell border can flip a raster cell. Two builds are the same
build when, in every table:

- the same shard files hold the same rows (by the table's key); every count, id, flag, integer
  and string is equal, where a number printed inside a string (a reject's losses) may differ by
  the float tolerance or one unit of its last printed digit, and the folders of absolute paths
  are ignored (builds read their sources from different places);
- floats agree elementwise to ``|a - b| <= atol + rtol * |a|`` (``a``: the reference), with
  infinities and NaNs in the same places;
- a raster (a per-cell column, shape ``height x width``) is beyond that tolerance in at most
  `raster_fraction` of a row's cells (at least `min_cells`); a mask (an integer raster) differs
  in at most `mask_fraction` of them (at least `min_cells`), each on a border of the reference.
"""

from __future__ import annotations

import math
import re
from collections import defaultdict
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from contract.dataset import BuiltDataset, open_dataset
from contract.parquet import read_table_file
from contract.schema import Column, TableSchema

_PATH_FOLDERS = re.compile(r"/[^\s'\"]*/")
# A number standing alone (not the digits of an id such as "chair_mo019" or a UUID).
_NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![\w.])")
_REPORTED = 20


@dataclass(frozen=True)
class Tolerances:
    """How far two builds of the same inputs may differ and still be the same build.

    Args:
        rtol: relative float tolerance (of the reference value).
        atol: absolute float tolerance, in the column's unit (metres, radians, features).
        mask_fraction: the share of a mask's cells (per row) that may differ, on its borders.
        raster_fraction: the share of a float raster's cells (per row) that may be beyond the
            float tolerance (a flipped mask cell moves the signed distance of its neighbourhood).
        min_cells: the least number of cells either share allows.
    """

    rtol: float = 1e-5
    atol: float = 1e-5
    mask_fraction: float = 1e-3
    raster_fraction: float = 2e-2
    min_cells: int = 4

    def cells(self, fraction: float, total: int) -> int:
        """Cells of a `total`-cell raster that `fraction` allows."""
        return max(self.min_cells, math.ceil(fraction * total))


@dataclass
class ColumnDelta:
    """What differs in one column over every compared row.

    Args:
        values: values (raster cells) compared.
        differing: values not bit-equal.
        beyond: values beyond the float tolerance (masks: differing cells).
        max_abs: the largest |a - b| of finite values.
        max_rel: the largest |a - b| / |a| of finite values with a != 0.
    """

    values: int = 0
    differing: int = 0
    beyond: int = 0
    max_abs: float = 0.0
    max_rel: float = 0.0

    def add(self, reference: np.ndarray, candidate: np.ndarray, beyond: int) -> None:
        both = np.isfinite(reference) & np.isfinite(candidate)
        gap = np.abs(reference[both] - candidate[both])
        self.values += reference.size
        self.differing += int((~_bit_equal(reference, candidate)).sum())
        self.beyond += beyond
        if gap.size:
            self.max_abs = max(self.max_abs, float(gap.max()))
            scale = np.abs(reference[both])
            nonzero = scale > 0
            if nonzero.any():
                self.max_rel = max(self.max_rel, float((gap[nonzero] / scale[nonzero]).max()))


@dataclass
class Comparison:
    """The outcome of `compare_datasets`: the problems found and, per column, what differs."""

    reference: str
    candidate: str
    tolerances: Tolerances
    problems: list[str] = field(default_factory=list)
    problem_count: int = 0
    columns: dict[str, ColumnDelta] = field(default_factory=lambda: defaultdict(ColumnDelta))

    @property
    def same(self) -> bool:
        """Whether the candidate is the reference's build within the tolerances."""
        return self.problem_count == 0

    def problem(self, where: str, message: str) -> None:
        self.problem_count += 1
        if len(self.problems) < _REPORTED:
            self.problems.append(f"{where}: {message}")

    def to_json(self) -> dict[str, Any]:
        """A JSON-able report; columns that are bit-equal everywhere are left out."""
        return {
            "reference": self.reference, "candidate": self.candidate, "same": self.same,
            "tolerances": asdict(self.tolerances), "problems": self.problem_count,
            "first_problems": self.problems,
            "columns_differing": {name: asdict(delta) for name, delta in sorted(self.columns.items())
                                  if delta.differing},
        }


def _bit_equal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a == b) | (np.isnan(a) & np.isnan(b))


def _close(reference: np.ndarray, candidate: np.ndarray, tol: Tolerances) -> np.ndarray:
    """Elementwise: within the float tolerance, non-finite values equal."""
    with np.errstate(invalid="ignore"):
        near = np.abs(reference - candidate) <= tol.atol + tol.rtol * np.abs(reference)
    return np.where(np.isfinite(reference) & np.isfinite(candidate), near, _bit_equal(reference, candidate))


def _last_digit(number: str) -> float:
    """One unit of the last printed digit of `number` ("0.025" -> 0.001, "1.5e-05" -> 1e-06)."""
    mantissa, _, exponent = number.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** min(300, int(exponent or 0) - decimals)


def masked_text(text: str) -> str:
    """`text` with the folders of absolute paths and every printed number masked."""
    return _NUMBER.sub("#", _PATH_FOLDERS.sub("<dir>/", text))


def printed_numbers(text: str) -> list[tuple[float, float]]:
    """(value, one unit of its last printed digit) of each number printed in `text`."""
    return [(float(n), _last_digit(n)) for n in _NUMBER.findall(_PATH_FOLDERS.sub("<dir>/", text))]


def same_text(reference: str, candidate: str, tol: Tolerances) -> bool:
    """Equal strings, but for the folders of absolute paths and the numbers printed in them."""
    if reference == candidate:
        return True
    if masked_text(reference) != masked_text(candidate):
        return False
    return all(abs(a - b) <= tol.atol + tol.rtol * abs(a) + unit
               for (a, unit), (b, _) in zip(printed_numbers(reference), printed_numbers(candidate), strict=True))


def _plain(value: float, exact: bool) -> str:
    return str(int(value)) if exact and np.isfinite(value) else repr(float(value))


def _clipped(value: Any, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def is_raster(column: Column) -> bool:
    """Whether a column holds one value per cell of a row's grid (shape `height x width`)."""
    return column.shape is not None and len(column.shape) == 2 and all(isinstance(d, str) for d in column.shape)


def is_numeric(type_: pa.DataType) -> bool:
    """Numbers or flags (else: strings or lists of strings)."""
    return pa.types.is_integer(type_) or pa.types.is_floating(type_) or pa.types.is_boolean(type_)


def _borders(mask: np.ndarray) -> np.ndarray:
    """Cells with a 4-neighbour of another value."""
    border = np.zeros(mask.shape, dtype=bool)
    vertical, horizontal = mask[1:] != mask[:-1], mask[:, 1:] != mask[:, :-1]
    border[1:] |= vertical
    border[:-1] |= vertical
    border[:, 1:] |= horizontal
    border[:, :-1] |= horizontal
    return border


def _keys(schema: TableSchema, table: pa.Table) -> list[tuple]:
    """Each row's key values (its index when the table has no key)."""
    if not schema.key:
        return [(i,) for i in range(table.num_rows)]
    return list(zip(*(table.column(name).to_pylist() for name in schema.key), strict=True))


def _paired_rows(schema: TableSchema, reference: pa.Table, candidate: pa.Table, where: str,
                 report: Comparison) -> tuple[list[int], list[int]]:
    """Row indices of both tables paired by the table's key (repeated keys in file order)."""
    rows: tuple[dict, dict] = (defaultdict(list), defaultdict(list))
    for side, table in zip(rows, (reference, candidate), strict=True):
        for index, key in enumerate(_keys(schema, table)):
            side[key].append(index)
    names = schema.key or ("row",)
    pairs: tuple[list[int], list[int]] = ([], [])
    for key, indices in rows[0].items():
        others = rows[1].get(key, [])
        if len(indices) != len(others):
            report.problem(where, f"{len(indices)} reference row(s) and {len(others)} candidate row(s) with "
                                  f"{dict(zip(names, key))}")
        pairs[0].extend(indices[: len(others)])
        pairs[1].extend(others[: len(indices)])
    for key in rows[1].keys() - rows[0].keys():
        report.problem(where, f"a candidate row the reference lacks: {dict(zip(names, key))}")
    return pairs


def values_and_lengths(array: pa.Array) -> tuple[np.ndarray, np.ndarray]:
    """(values as float64, per-row lengths) of a list column; scalars have length 1."""
    if pa.types.is_list(array.type) or pa.types.is_fixed_size_list(array.type):
        lengths = pc.list_value_length(array).to_numpy(zero_copy_only=False)
        values = array.flatten()
    else:
        lengths, values = np.ones(len(array), dtype=np.int64), array
    return values.to_numpy(zero_copy_only=False).astype(np.float64), lengths


def _compare_numbers(column: Column, reference: pa.Array, candidate: pa.Array, keys: Sequence[Any],
                     where: str, tol: Tolerances, report: Comparison, delta: ColumnDelta) -> None:
    a, a_lengths = values_and_lengths(reference)
    b, b_lengths = values_and_lengths(candidate)
    if not np.array_equal(a_lengths, b_lengths):
        row = int(np.flatnonzero(a_lengths != b_lengths)[0])
        report.problem(where, f"{column.name} of {keys[row]}: {a_lengths[row]} values, candidate {b_lengths[row]}")
        return
    exact = not pa.types.is_floating(column.dtype)
    ok = _bit_equal(a, b) if exact else _close(a, b, tol)
    delta.add(a, b, int((~ok).sum()))
    if ok.all():
        return
    starts = np.concatenate([[0], np.cumsum(a_lengths)])
    for row in np.unique(np.searchsorted(starts, np.flatnonzero(~ok), side="right") - 1)[:_REPORTED]:
        part = slice(starts[row], starts[row + 1])
        bad = np.flatnonzero(~ok[part])
        first = int(bad[0])
        report.problem(where, f"{column.name} of {keys[row]}: {len(bad)} of {a_lengths[row]} values differ (first "
                              f"at {first}: {_plain(a[part][first], exact)} vs {_plain(b[part][first], exact)})")


def _compare_rasters(column: Column, reference: pa.Table, candidate: pa.Table, keys: Sequence[Any], where: str,
                     tol: Tolerances, report: Comparison, delta: ColumnDelta) -> None:
    heights, widths = (reference.column(d).to_numpy() for d in column.shape)
    a_all, a_lengths = values_and_lengths(reference.column(column.name).combine_chunks())
    b_all, b_lengths = values_and_lengths(candidate.column(column.name).combine_chunks())
    starts = np.concatenate([[0], np.cumsum(a_lengths)])
    is_mask = not pa.types.is_floating(column.dtype)
    for row, key in enumerate(keys):
        cells = int(heights[row] * widths[row])
        if a_lengths[row] != cells or b_lengths[row] != cells:
            report.problem(where, f"{column.name} of {key}: {a_lengths[row]} and {b_lengths[row]} cells, not {cells}")
            continue
        a = a_all[starts[row]: starts[row + 1]].reshape(heights[row], widths[row])
        b = b_all[starts[row]: starts[row + 1]].reshape(heights[row], widths[row])
        off = ~_bit_equal(a, b) if is_mask else ~_close(a, b, tol)
        count = int(off.sum())
        delta.add(a, b, count)
        allowed = tol.cells(tol.mask_fraction if is_mask else tol.raster_fraction, cells)
        if count > allowed:
            report.problem(where, f"{column.name} of {key}: {count} of {cells} cells differ (at most {allowed})")
        elif is_mask and (off & ~_borders(a)).any():
            report.problem(where, f"{column.name} of {key}: {int((off & ~_borders(a)).sum())} differing cells "
                                  "are not on a border of the reference mask")


def _compare_texts(column: Column, reference: pa.Array, candidate: pa.Array, keys: Sequence[Any], where: str,
                   tol: Tolerances, report: Comparison, delta: ColumnDelta) -> None:
    bad = 0
    for key, a, b in zip(keys, reference.to_pylist(), candidate.to_pylist(), strict=True):
        a_items, b_items = (a, b) if isinstance(a, list) else ([a], [b])
        if a_items == b_items:
            continue
        delta.differing += 1
        if len(a_items) != len(b_items) or not all(
                x is None and y is None or x is not None and y is not None and same_text(x, y, tol)
                for x, y in zip(a_items, b_items)):
            bad += 1
            report.problem(where, f"{column.name} of {key}: {_clipped(a)} vs {_clipped(b)}")
    delta.values += len(keys)
    delta.beyond += bad


def compare_tables(schema: TableSchema, reference: pa.Table, candidate: pa.Table, where: str,
                   tol: Tolerances, report: Comparison) -> None:
    """Compare two versions of one shard's rows column by column into `report`."""
    ref_rows, cand_rows = _paired_rows(schema, reference, candidate, where, report)
    reference = reference.take(pa.array(ref_rows, pa.int64()))
    candidate = candidate.take(pa.array(cand_rows, pa.int64()))
    keys = [dict(zip(schema.key or ("row",), key)) for key in _keys(schema, reference)]
    for column in schema.columns:
        delta = report.columns[f"{schema.name}.{column.name}"]
        a, b = reference.column(column.name).combine_chunks(), candidate.column(column.name).combine_chunks()
        if is_raster(column):
            _compare_rasters(column, reference, candidate, keys, where, tol, report, delta)
        elif is_numeric(column.dtype):
            _compare_numbers(column, a, b, keys, where, tol, report, delta)
        else:
            _compare_texts(column, a, b, keys, where, tol, report, delta)


def _shards(dataset: BuiltDataset, table: str) -> dict[str, Path]:
    return {shard.path: dataset.root / shard.path for shard in dataset.manifest.files(table)}


def _shard_pairs(reference: BuiltDataset, candidate: BuiltDataset, table: str,
                 report: Comparison) -> Iterator[tuple[str, Path, Path]]:
    ref, cand = _shards(reference, table), _shards(candidate, table)
    for name in sorted(ref.keys() ^ cand.keys()):
        report.problem(name, "only in the " + ("reference" if name in ref else "candidate"))
    for name in sorted(ref.keys() & cand.keys()):
        yield name, ref[name], cand[name]


def compare_datasets(reference: Path, candidate: Path, tol: Tolerances = Tolerances()) -> Comparison:
    """Compare two builds of one dataset shard by shard (memory: two shards at a time).

    Raises DatasetError when either folder is not a finished build.
    """
    ref, cand = open_dataset(reference), open_dataset(candidate)
    report = Comparison(str(reference), str(candidate), tol)
    if ref.name != cand.name:
        report.problem(str(candidate), f"a {cand.name} build, the reference is {ref.name}")
        return report
    for schema in ref.contract.tables:
        for name, ref_path, cand_path in _shard_pairs(ref, cand, schema.name, report):
            compare_tables(schema, read_table_file(ref_path, schema), read_table_file(cand_path, schema),
                           name, tol, report)
    return report
