import os

import numpy as np

from pipelines.build.executor import ExecutorConfig, run_build
from pipelines.build.memory import MIB, peak_rss_bytes, process_peaks, reset_peak, rss_bytes
from tests.pipelines import fake_dataset


def test_peak_rises_with_an_allocation_and_reset_lowers_it():
    before = peak_rss_bytes()
    block = np.ones(64 * MIB // 8)  # 64 MiB, touched
    assert peak_rss_bytes() >= before and peak_rss_bytes() >= 64 * MIB
    del block
    if reset_peak():
        assert peak_rss_bytes() <= rss_bytes() + 4 * MIB


def test_process_peaks_keeps_each_process_largest_peak():
    shards = [{"stage": "pairs", "host": "h", "pid": 1, "peak_rss_bytes": 100 * MIB, "seconds": 1.0},
              {"stage": "pairs", "host": "h", "pid": 1, "peak_rss_bytes": 300 * MIB, "seconds": 2.0},
              {"stage": "rooms", "host": "h", "pid": 2, "peak_rss_bytes": 200 * MIB, "seconds": 0.5}]
    report = process_peaks(shards, 50 * MIB)
    assert report["parent"] == {"pid": os.getpid(), "max_rss_mib": 50.0}
    assert report["max_worker_rss_mib"] == 300.0
    assert report["workers"] == [
        {"stage": "pairs", "host": "h", "pid": 1, "shards": 2, "seconds": 3.0, "max_rss_mib": 300.0},
        {"stage": "rooms", "host": "h", "pid": 2, "shards": 1, "seconds": 0.5, "max_rss_mib": 200.0}]
    assert process_peaks([], 0)["max_worker_rss_mib"] is None


def test_run_build_reports_every_built_shard_process(tmp_path):
    (tmp_path / "ctl").mkdir()
    tasks = fake_dataset.tasks(tmp_path / "ctl")
    processes: list[dict] = []
    run_build(tasks, fake_dataset.build_shard, tmp_path / "out", fake_dataset.spec(),
              ExecutorConfig(workers=2, progress=False), processes)
    assert sorted(p["shard"] for p in processes) == sorted(t.name for t in tasks)
    assert os.getpid() not in {p["pid"] for p in processes}  # the pool's workers, not the parent
    assert all(p["peak_rss_bytes"] > 10 * MIB and p["seconds"] >= 0 for p in processes)
    again: list[dict] = []  # a resumed build builds nothing, so reports nothing
    run_build(tasks, fake_dataset.build_shard, tmp_path / "out", fake_dataset.spec(), ExecutorConfig(progress=False), again)
    assert again == []
