import json

import pytest

from pipelines.bench import BENCHMARKS, run_benchmarks


def test_each_benchmark_writes_its_json_with_the_machine(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no data/datasets_summary.json here
    results = run_benchmarks(tmp_path / "bench", ["loco3dfront_build", "sampaug_build"])
    for name in ("loco3dfront_build", "sampaug_build"):
        written = json.loads((tmp_path / "bench" / f"{name}.json").read_text())
        assert written == results[name] and "make datasets" in written["note"]
        assert written["bench_seconds"] >= 0 and set(written["machine"]) == {"python", "cpus", "machine"}


def test_unknown_benchmarks_are_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown"):
        run_benchmarks(tmp_path, ["nope"])
    assert set(BENCHMARKS) == {"motion", "rooms", "placement", "loco3dfront_build", "fitting", "sampaug_build",
                               "datasets_memory", "model", "body_model"}
