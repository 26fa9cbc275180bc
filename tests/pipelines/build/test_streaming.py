"""A shard function that yields its rows writes the same files as one that returns them."""

from collections import Counter

import pytest

from contract.errors import DatasetError
from pipelines.build.executor import ExecutorConfig, run_build
from tests.pipelines import fake_dataset

QUIET = ExecutorConfig(progress=False)


def _streamed_shard(task) -> dict:
    """fake_dataset's shard, its pairs yielded row by row; counts and rejects filled meanwhile."""
    whole = fake_dataset.build_shard(task)
    pairs, rejects = whole["tables"]["pairs"], whole["tables"]["rejects"]
    counts: Counter[str] = Counter()
    streamed_rejects: list[dict] = []

    def rows():
        for i, item in enumerate(pairs["item_id"]):
            counts["kept"] += 1
            yield {"item_id": item, "num_frames": pairs["num_frames"][i], "features": pairs["features"][i]}
        streamed_rejects.extend({"item_id": item, "reason": reason}
                                for item, reason in zip(rejects["item_id"], rejects["reason"]))

    return {"tables": {"pairs": rows(), "rejects": streamed_rejects}, "counts": counts}


def _files(out):
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def test_yielded_rows_write_the_same_bytes_counts_and_stats(tmp_path):
    (tmp_path / "ctl").mkdir()
    tasks = fake_dataset.tasks(tmp_path / "ctl", num_train=30, items_per_shard=12)
    whole = run_build(tasks, fake_dataset.build_shard, tmp_path / "whole", fake_dataset.spec(), QUIET)
    streamed = run_build(tasks, _streamed_shard, tmp_path / "streamed", fake_dataset.spec(), QUIET)
    assert whole.to_json() == streamed.to_json()
    assert _files(tmp_path / "whole") == _files(tmp_path / "streamed")


def test_a_bad_yielded_row_names_the_shard_and_leaves_no_file(tmp_path):
    (tmp_path / "ctl").mkdir()
    tasks = fake_dataset.tasks(tmp_path / "ctl", num_train=3, num_test=0)

    def bad(task):
        return {"tables": {"pairs": iter([{"item_id": "x"}]), "rejects": []}}

    with pytest.raises(Exception, match="train-00000-of-00001") as info:
        run_build(tasks, bad, tmp_path / "out", fake_dataset.spec(), QUIET)
    assert "columns differ" in str(info.value) or isinstance(info.value.__cause__, DatasetError)
    assert not [p for p in (tmp_path / "out" / "pairs").rglob("*") if p.is_file()]  # nor a temporary
