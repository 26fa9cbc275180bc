"""Fingerprints: counts exact, sums within the tolerances."""

import copy

import numpy as np

from contract.fingerprint import compare_fingerprints, table_fingerprint
from tests.contract.test_compare import SCHEMA, _mask, _rows, _table


def _fingerprint(rows: list[dict]) -> dict:
    return {"fingerprint_format": 1, "dataset": "d", "schema_version": "2.0",
            "tables": {"rooms": table_fingerprint(SCHEMA, [("rooms/a.parquet", _table(rows))])}}


def test_a_fingerprint_matches_its_build_with_last_bit_noise_and_a_flipped_border_cell():
    rows = _rows()
    noisy = copy.deepcopy(rows)
    noisy[0]["path"] = np.nextafter(noisy[0]["path"], np.float32(np.inf))
    mask = _mask()
    mask[10, 20] = 0
    noisy[1]["walkable"] = mask.ravel()
    assert compare_fingerprints(_fingerprint(rows), _fingerprint(noisy)) == []


def test_a_fingerprint_tells_a_changed_count_sum_text_or_row_count():
    reference = _fingerprint(_rows())
    changes = {
        "rooms.count: sum 12, candidate 13": lambda r: r[0].update(count=5),
        "rooms.area: sum": lambda r: r[0].update(area=r[0]["area"] + 1e-3),
        "rooms.details:": lambda r: r[0].update(details="another message"),
        "rooms: shards and rows": lambda r: r.pop(),
    }
    for expected, change in changes.items():
        rows = _rows()
        change(rows)
        problems = compare_fingerprints(reference, _fingerprint(rows))
        assert any(p.startswith(expected) for p in problems), (expected, problems)
