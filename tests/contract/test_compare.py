"""Two versions of a table compared within the stated tolerances."""

import numpy as np
import pyarrow as pa
import pytest

from contract.compare import Comparison, Tolerances, compare_tables, same_text
from contract.schema import Column, TableSchema

TOL = Tolerances()
SCHEMA = TableSchema("d", "rooms", "rooms", (
    Column("room_id", pa.string(), "id"),
    Column("count", pa.int32(), "a count"),
    Column("area", pa.float64(), "m2"),
    Column("path", pa.float32(), "points", ("count", 2)),
    Column("height", pa.int32(), "rows"),
    Column("width", pa.int32(), "columns"),
    Column("walkable", pa.uint8(), "mask", ("height", "width")),
    Column("distance", pa.float32(), "raster", ("height", "width")),
    Column("details", pa.string(), "text"),
), key=("room_id",))


def _mask() -> np.ndarray:
    mask = np.zeros((40, 50), dtype=np.uint8)
    mask[10:30, 10:40] = 1
    return mask


def _rows(n: int = 3) -> list[dict]:
    rng = np.random.default_rng(0)
    return [{"room_id": f"r{i}", "count": 4, "area": 12.5 + i, "path": rng.normal(size=8).astype(np.float32),
             "height": 40, "width": 50, "walkable": _mask().ravel(),
             "distance": rng.uniform(-1, 1, 2000).astype(np.float32),
             "details": f"/tmp/a{i}/house.json: mean contact distance 0.025 m > 0.020 m"} for i in range(n)]


def _table(rows: list[dict]) -> pa.Table:
    schema = SCHEMA.arrow()
    return pa.Table.from_pylist([{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()}
                                 for r in rows], schema=schema)


def _compare(changed: list[dict], reference: list[dict] | None = None) -> Comparison:
    report = Comparison("a", "b", TOL)
    compare_tables(SCHEMA, _table(reference or _rows()), _table(changed), "rooms/x.parquet", TOL, report)
    return report


def test_the_same_rows_in_another_order_with_last_bit_noise_are_the_same_build():
    rows = _rows()[::-1]
    rows[0]["path"] = np.nextafter(rows[0]["path"], np.float32(np.inf))
    rows[1]["area"] += 1e-12
    rows[2]["details"] = "/other/folder/house.json: mean contact distance 0.024 m > 0.020 m"
    report = _compare(rows)
    assert report.same, report.problems
    assert report.columns["rooms.path"].differing == 8 and report.columns["rooms.area"].differing == 1


@pytest.mark.parametrize("change, message", [
    (lambda r: r.update(area=r["area"] * (1 + 1e-4)), "area of {'room_id': 'r1'}: 1 of 1 values differ"),
    (lambda r: r.update(count=5), "count of {'room_id': 'r1'}"),
    (lambda r: r["path"].__setitem__(3, r["path"][3] + 1e-3), "path of {'room_id': 'r1'}: 1 of 8 values differ"),
    (lambda r: r.update(details=r["details"].replace("0.025", "0.030")), "details of {'room_id': 'r1'}"),
    (lambda r: r.update(details=r["details"].replace("contact", "penetration")), "details of {'room_id': 'r1'}"),
    (lambda r: r.update(room_id="r9"), "a candidate row the reference lacks: {'room_id': 'r9'}"),
])
def test_a_change_beyond_the_tolerances_names_the_row_and_column(change, message):
    rows = _rows()
    change(rows[1])
    report = _compare(rows)
    assert not report.same
    assert any(message in problem for problem in report.problems), report.problems


def test_a_mask_may_differ_in_a_few_border_cells_only():
    rows = _rows()
    mask = _mask()
    mask[10, 20:23] = 0  # three cells on the border of the walkable block
    rows[0]["walkable"] = mask.ravel()
    assert _compare(rows).same
    mask[20, 25] = 0  # inside the block: not a border cell
    rows[0]["walkable"] = mask.ravel()
    assert "not on a border" in _compare(rows).problems[0]
    many = _mask()
    many[10, 10:40] = 0  # 30 border cells > 0.1 % of 2000 (at least 4)
    rows[0]["walkable"] = many.ravel()
    assert "30 of 2000 cells differ (at most 4)" in _compare(rows).problems[0]


def test_a_float_raster_may_be_off_in_two_percent_of_its_cells():
    rows = _rows()
    rows[2]["distance"] = rows[2]["distance"].copy()
    rows[2]["distance"][:40] += 0.05
    assert _compare(rows).same
    rows[2]["distance"][:41] += 0.05
    assert "41 of 2000 cells differ (at most 40)" in _compare(rows).problems[0]


def test_numbers_in_texts_may_differ_by_their_last_printed_digit():
    assert same_text("depth 0.025 m", "depth 0.026 m", TOL)
    assert not same_text("depth 0.025 m", "depth 0.027 m", TOL)
    assert same_text('{"loss": 1.5e-05}', '{"loss": 1.6e-05}', TOL)
    assert not same_text("chair_mo019", "chair_mo020", TOL)  # digits of an id are not numbers
    assert same_text("/tmp/x/a.json: bad", "/data/y/a.json: bad", TOL)
