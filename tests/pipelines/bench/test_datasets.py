import time

import pytest

from pipelines.bench.datasets import DatasetsBenchConfig, LoadSampler, bench_datasets, machine, process_rows
from pipelines.build.datasets import SOURCES_MARKER
from tests.pipelines.cli_helpers import assert_user_error


def test_the_bench_refuses_a_used_folder_and_other_sources(tmp_path):
    used = tmp_path / "used"
    used.mkdir()
    (used / "x").write_text("")
    with pytest.raises(ValueError, match="not a new folder"):
        bench_datasets(DatasetsBenchConfig(used))
    sources = tmp_path / "sources"
    sources.mkdir()
    (sources / SOURCES_MARKER).write_text("{}")
    with pytest.raises(ValueError, match="not the finished sources of scale 'small'"):
        bench_datasets(DatasetsBenchConfig(tmp_path / "new", sources=sources))
    with pytest.raises(ValueError, match="unknown scale"):
        DatasetsBenchConfig(tmp_path, scale="huge")


def test_the_command_refuses_a_used_folder_in_one_line(tmp_path, capsys):
    (tmp_path / "x").write_text("")
    assert_user_error(capsys, ["bench-datasets", "--data", tmp_path], "not a new folder")
    assert_user_error(capsys, ["bench-datasets", "--data", tmp_path / "new", "--scale", "huge"], "not a scale")


def test_process_rows_list_every_process_largest_first():
    memory = lambda parent, workers: {"parent": {"pid": 1, "max_rss_mib": parent}, "workers": workers}  # noqa: E731
    report = {"sources": {"memory": memory(90.0, [])},
              "loco3dfront": {"memory": memory(200.0, [{"stage": "pairs", "host": "h", "pid": 2, "shards": 3,
                                                         "seconds": 1.0, "max_rss_mib": 700.0}])},
              "sampaug": {"memory": memory(300.0, [])}}
    rows = process_rows(report)
    assert [(r["dataset"], r["role"], r["max_rss_mib"]) for r in rows] == [
        ("loco3dfront", "worker", 700.0), ("sampaug", "parent", 300.0), ("loco3dfront", "parent", 200.0),
        ("sources", "parent", 90.0)]


def test_load_sampler_and_machine():
    with LoadSampler(0.05) as load:
        time.sleep(0.2)
    summary = load.summary()
    assert summary["samples"] >= 3 and summary["load1_max"] >= summary["load1_mean"] >= 0
    info = machine()
    assert info["cpus"] >= 1 and info["memory_gib"] > 0
