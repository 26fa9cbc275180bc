import subprocess
import sys
from pathlib import Path

import pytest

from pipelines.build.executor import BuildError, ExecutorConfig, PlanChangedError, ShardTask, plan_shards, run_build
from tests.pipelines import fake_dataset

REPO = Path(__file__).resolve().parents[3]
QUIET = ExecutorConfig(progress=False)


def _build(ctl: Path, out: Path, config: ExecutorConfig = QUIET, **task_kw):
    return run_build(fake_dataset.tasks(ctl, **task_kw), fake_dataset.build_shard, out, fake_dataset.spec(), config)


def _snapshot(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def _calls(ctl: Path) -> dict[str, int]:
    return {p.name.removeprefix("calls-"): len(p.read_text().splitlines()) for p in ctl.glob("calls-*")}


@pytest.fixture
def ctl(tmp_path) -> Path:
    path = tmp_path / "ctl"
    path.mkdir()
    return path


def test_plan_shards_sorts_ids_and_names_shards():
    tasks = plan_shards({"train": ["c", "a", "e", "b", "d"], "test": []}, 2, "ds", None)
    assert [t.name for t in tasks] == [
        "test-00000-of-00001", "train-00000-of-00003", "train-00001-of-00003", "train-00002-of-00003",
    ]
    assert [t.item_ids for t in tasks] == [(), ("a", "b"), ("c", "d"), ("e",)]


def test_plan_shards_rejects_leaks_and_bad_sizes():
    with pytest.raises(ValueError, match="'a' appears twice"):
        plan_shards({"train": ["a"], "test": ["a"]}, 2, "ds", None)
    with pytest.raises(ValueError, match="items_per_shard"):
        plan_shards({"train": ["a"]}, 0, "ds", None)


def test_one_and_two_workers_write_identical_bytes(tmp_path, ctl):
    one = _build(ctl, tmp_path / "one")
    two = _build(ctl, tmp_path / "two", ExecutorConfig(workers=2, progress=False))
    assert one.to_json() == two.to_json()
    snap = _snapshot(tmp_path / "one")
    assert snap == _snapshot(tmp_path / "two")
    assert "pairs/train-00003-of-00004.parquet" in snap and "manifest.json" in snap


def test_failing_shard_is_reported_others_complete_and_rerun_builds_only_it(tmp_path, ctl):
    (ctl / "raise-train-00001-of-00004").touch()
    with pytest.raises(BuildError, match=r"train-00001-of-00004: RuntimeError: injected failure") as info:
        _build(ctl, tmp_path / "out", ExecutorConfig(workers=2, progress=False))
    assert [f.shard for f in info.value.failures] == ["train-00001-of-00004"]
    done = sorted(p.name for p in (tmp_path / "out" / "_complete").iterdir())
    assert len(done) == 4 and "train-00001-of-00004.json" not in done
    assert not (tmp_path / "out" / "manifest.json").exists()

    (ctl / "raise-train-00001-of-00004").unlink()
    _build(ctl, tmp_path / "out")
    calls = _calls(ctl)
    assert calls.pop("train-00001-of-00004") == 2 and set(calls.values()) == {1}
    _build(ctl, tmp_path / "reference")
    assert _snapshot(tmp_path / "out") == _snapshot(tmp_path / "reference")


def test_killed_build_resumes_without_recomputing_complete_shards(tmp_path, ctl):
    _build(ctl, tmp_path / "reference")
    before = _calls(ctl)
    (ctl / "exit-train-00002-of-00004").touch()
    script = (
        "import sys; from pathlib import Path; from tests.pipelines.build.test_executor import _build;"
        "_build(Path(sys.argv[1]), Path(sys.argv[2]))"
    )
    killed = subprocess.run([sys.executable, "-c", script, str(ctl), str(tmp_path / "out")], cwd=REPO)
    assert killed.returncode == 3
    assert len(list((tmp_path / "out" / "_complete").iterdir())) == 3

    _build(ctl, tmp_path / "out")
    delta = {k: v - before[k] for k, v in _calls(ctl).items()}
    # test-0, train-0, train-1 ran once; train-2 was killed then rerun; train-3 ran on resume.
    assert delta == {"test-00000-of-00001": 1, "train-00000-of-00004": 1, "train-00001-of-00004": 1,
                     "train-00002-of-00004": 2, "train-00003-of-00004": 1}
    assert _snapshot(tmp_path / "out") == _snapshot(tmp_path / "reference")


def test_resume_removes_stale_tmp_and_rebuilds_a_corrupted_shard(tmp_path, ctl):
    out = tmp_path / "out"
    _build(ctl, out)
    reference = _snapshot(out)
    stale = out / "pairs" / ".train-00000-of-00004.parquet.tmp-999"
    stale.write_bytes(b"half written")
    (out / "rejects" / "train-00002-of-00004.parquet").write_bytes(b"bit rot")
    _build(ctl, out)
    assert not stale.exists()
    assert _snapshot(out) == reference
    assert _calls(ctl)["train-00002-of-00004"] == 2 and _calls(ctl)["train-00001-of-00004"] == 1


def test_changed_plan_is_refused_unless_overwrite(tmp_path, ctl):
    out = tmp_path / "out"
    _build(ctl, out, items_per_shard=3)
    with pytest.raises(PlanChangedError, match=r"different plan.*num_shards"):
        _build(ctl, out, items_per_shard=5)
    reseeded = plan_shards({"train": ["a"], "test": ["b"]}, 3, "fake", fake_dataset.FakeConfig(str(ctl), seed=8))
    with pytest.raises(PlanChangedError, match="config_hash"):
        run_build(reseeded, fake_dataset.build_shard, out, fake_dataset.spec(), QUIET)
    _build(ctl, out, ExecutorConfig(overwrite=True, progress=False), items_per_shard=5)
    assert sorted(p.name for p in (out / "pairs").iterdir()) == [
        "test-00000-of-00001.parquet", "train-00000-of-00002.parquet", "train-00001-of-00002.parquet",
    ]
    assert len(list((out / "_complete").iterdir())) == 3


def _bad_shard(task: ShardTask) -> dict:
    return {"tables": {"pairs": {"item_id": list(task.item_ids)}}}


def test_malformed_shard_output_fails_naming_the_shard(tmp_path, ctl):
    tasks = fake_dataset.tasks(ctl, num_train=2, num_test=1)
    with pytest.raises(BuildError, match=r"test-00000-of-00001: DatasetError: fake shard test-00000-of-00001 table 'pairs'.*missing"):
        run_build(tasks, _bad_shard, tmp_path / "out", fake_dataset.spec(), QUIET)


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False)
    yield ray
    ray.shutdown()


@pytest.mark.ray
def test_ray_backend_matches_local_bytes_and_reports_failures(tmp_path, ctl, ray_cluster):
    _build(ctl, tmp_path / "local")
    _build(ctl, tmp_path / "ray", ExecutorConfig(backend="ray", progress=False))
    assert _snapshot(tmp_path / "ray") == _snapshot(tmp_path / "local")
    (ctl / "raise-test-00000-of-00001").touch()
    with pytest.raises(BuildError, match="test-00000-of-00001: .*injected failure"):
        _build(ctl, tmp_path / "ray-fail", ExecutorConfig(backend="ray", progress=False))
    assert len(list((tmp_path / "ray-fail" / "_complete").iterdir())) == 4
    assert ray_cluster.is_initialized()  # the executor leaves a cluster it did not start running


@pytest.mark.ray
def test_ray_backend_starts_and_stops_a_cluster_when_none_runs(tmp_path, ctl):
    # A fresh process, so that no cluster is running there.
    script = (
        "import sys, ray; from pathlib import Path; from pipelines.build.executor import ExecutorConfig;"
        "from tests.pipelines.build.test_executor import _build;"
        "m = _build(Path(sys.argv[1]), Path(sys.argv[2]), ExecutorConfig(backend='ray', workers=2, progress=False),"
        " num_train=2, num_test=1);"
        "assert not ray.is_initialized(); print(m.num_rows('pairs') + m.num_rows('rejects'))"
    )
    done = subprocess.run([sys.executable, "-c", script, str(ctl), str(tmp_path / "out")], cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split()[-1] == "3"


def _stage_shard(task: ShardTask) -> dict:
    """A second stage: one `summary` row per item, in its own table."""
    return {"tables": {"summary": {"item_id": list(task.item_ids), "reason": ["none"] * len(task.item_ids)}}}


def test_two_stages_share_a_directory_resume_separately_and_merge_one_manifest(tmp_path, ctl):
    import dataclasses

    import pyarrow as pa

    from contract.dataset import open_dataset
    from contract.schema import Column, TableSchema
    from contract.tables import DatasetContract
    from pipelines.build.executor import DatasetSpec, merge_stage_manifests

    out = tmp_path / "out"
    first_spec = dataclasses.replace(fake_dataset.spec(), stage="first")
    summary = TableSchema("fake", "summary", "one row per item", (
        Column("item_id", pa.string(), "item id"), Column("reason", pa.string(), "placeholder reason")))
    second_spec = DatasetSpec(name="fake", tables={"summary": summary}, rejects_table=None, stage="second")
    second_tasks = plan_shards({"train": ["a", "b", "c"]}, 2, "fake", {"k": 1})
    first = run_build(fake_dataset.tasks(ctl), fake_dataset.build_shard, out, first_spec, QUIET)
    second = run_build(second_tasks, _stage_shard, out, second_spec, QUIET)
    assert not (out / "manifest.json").exists()
    contract = DatasetContract("fake", "two stages", (*fake_dataset.CONTRACT.tables, summary))
    assert open_dataset(out, stage="first", contract=contract).manifest.num_rows("pairs") == first.num_rows("pairs")
    merged = merge_stage_manifests(out, {"first": first, "second": second})
    assert sorted(merged.tables) == ["pairs", "rejects", "summary"]
    assert set(merged.config) == {"first", "second"}
    assert open_dataset(out, contract=contract).table("summary").num_rows == 3
    assert (out / "_complete" / "first").is_dir() and (out / "_complete" / "second").is_dir()
    calls = _calls(ctl)
    run_build(fake_dataset.tasks(ctl), fake_dataset.build_shard, out, first_spec, QUIET)
    assert _calls(ctl) == calls  # the first stage resumed from its own markers
