import numpy as np
import pyarrow as pa
import pytest

from pipelines.build.stats import RunningStats, column_samples, merge_all


def test_merged_partials_equal_one_pass_numpy():
    rng = np.random.default_rng(0)
    x = rng.normal(loc=1e4, scale=0.5, size=(1000, 5))  # large offset: naive sums lose digits
    cuts = [0, 1, 7, 300, 301, 999, 1000]
    parts = [RunningStats.from_samples(x[a:b]) for a, b in zip(cuts, cuts[1:])]
    merged = merge_all(parts)
    assert merged.count == 1000
    np.testing.assert_allclose(merged.mean, x.mean(axis=0), rtol=0, atol=1e-9)
    np.testing.assert_allclose(merged.std(), x.std(axis=0), rtol=1e-10)


def test_merge_ignores_empty_partials_and_checks_dims():
    a = RunningStats.from_samples(np.arange(6.0).reshape(3, 2))
    assert a.merge(RunningStats.empty(2)) is a
    assert RunningStats.empty(2).merge(a) is a
    with pytest.raises(ValueError, match="dim"):
        a.merge(RunningStats.empty(3))
    assert merge_all([]) is None


def test_json_round_trip_is_exact_and_tuple_coerces():
    s = RunningStats.from_samples(np.random.default_rng(1).normal(size=(10, 4)))
    back = RunningStats.from_json(s.to_json())
    assert back.count == s.count and np.array_equal(back.mean, s.mean) and np.array_equal(back.m2, s.m2)
    t = RunningStats.coerce((s.count, s.mean, s.m2))
    assert np.array_equal(t.m2, s.m2)


def test_std_of_nothing_raises():
    with pytest.raises(ValueError):
        RunningStats.empty(2).std()


def test_column_samples_reshapes_flat_lists():
    col = pa.array([[1, 2, 3, 4, 5, 6], [7, 8, 9]], type=pa.list_(pa.float32()))
    table = pa.table({"f": col})
    np.testing.assert_array_equal(column_samples(table, "f", 3), np.arange(1, 10).reshape(3, 3))
    with pytest.raises(ValueError, match="multiple"):
        column_samples(table, "f", 2)


def test_file_stats_are_the_whole_columns_bit_for_bit(tmp_path):
    from contract.parquet import ROW_GROUP_SIZE, write_table_file
    from pipelines.build.stats import file_stats
    from tests.pipelines import fake_dataset

    rng = np.random.default_rng(3)
    frames = rng.integers(0, 9, size=2 * ROW_GROUP_SIZE + 7)
    rows = [{"item_id": f"i{k}", "num_frames": int(n),
             "features": (rng.normal(size=(n, fake_dataset.DIM)) * 50 + 3).astype(np.float32)}
            for k, n in enumerate(frames)]
    path = tmp_path / "pairs.parquet"
    write_table_file(path, rows, fake_dataset.PAIRS)
    whole = RunningStats.from_samples(np.concatenate([r["features"] for r in rows]))
    streamed = file_stats(path, "features", fake_dataset.DIM)
    assert streamed.count == whole.count
    assert np.array_equal(streamed.mean, whole.mean) and np.array_equal(streamed.m2, whole.m2)
    write_table_file(path, [], fake_dataset.PAIRS)
    assert file_stats(path, "features", fake_dataset.DIM).count == 0
