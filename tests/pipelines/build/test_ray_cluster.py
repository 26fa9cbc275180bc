"""`--backend ray --address ...` on a cluster: a head (no CPUs for tasks) and two worker nodes of
one CPU each, separate processes on this machine (tests.helpers.ray_cluster), writing to a
folder every node sees. Shards land on both workers and are byte-identical to a local build; a
worker node killed mid-shard loses that shard, which is built again on the other node; and
`generate-batch --backend ray` runs its rows on the same cluster."""

from __future__ import annotations

import hashlib
import json
import os
import socket
import threading
import time
from pathlib import Path

import pytest

from pipelines.build.executor import BuildError, ExecutorConfig, run_build
from pipelines.build.markers import ShardMarker, read_valid_marker
from tests.helpers.ray_cluster import local_cluster, paced_shard, top_up, wait_for_file
from tests.pipelines import fake_dataset
from tests.pipelines.cli_helpers import run
from tests.pipelines.generation.test_batch import GENERATED, _args, _summary, _two_rows

# One cluster for the module: under `make test`'s xdist (--dist loadgroup) its tests share a worker.
pytestmark = [pytest.mark.ray, pytest.mark.ray_cluster, pytest.mark.xdist_group("ray_cluster")]

STALLED = "train-00000-of-00004"


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("ray")
    with local_cluster(workers=2, cpus_per_worker=1) as started:
        yield started


@pytest.fixture
def workers(cluster) -> dict[str, object]:
    """The two worker nodes by Ray node id (a killed one replaced first)."""
    top_up(cluster, workers=2)
    return {node.node_id: node for node in cluster.worker_nodes}


@pytest.fixture(scope="module")
def driver(cluster):
    """This process connected to the cluster for the rest of the module: later builds share one
    Ray job and its worker processes (the first test and generate-batch connect by address)."""
    import ray

    ray.init(address=cluster.address)
    yield cluster
    ray.shutdown()


@pytest.fixture
def ctl(tmp_path) -> Path:
    path = tmp_path / "ctl"
    path.mkdir()
    return path


def _build(ctl: Path, out: Path, config: ExecutorConfig):
    return run_build(fake_dataset.tasks(ctl), paced_shard, out, fake_dataset.spec(), config)


def _on(cluster, **changes) -> ExecutorConfig:
    return ExecutorConfig(backend="ray", address=cluster.address, progress=False, **changes)


def _markers(out: Path) -> dict[str, ShardMarker]:
    return {p.stem: ShardMarker.from_json(json.loads(p.read_text())) for p in sorted((out / "_complete").glob("*.json"))}


def _content(out: Path) -> dict[str, str]:
    """sha256 of every file of the build but the markers (which also say where a shard was built)."""
    return {str(p.relative_to(out)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(out.rglob("*"))
            if p.is_file() and p.parent.name != "_complete"}


def _assert_same_as_local(out: Path, local: Path) -> None:
    assert _content(out) == _content(local)
    assert any(name.endswith(".parquet") for name in _content(out))
    assert {n: m.to_json() | {"built_on": {}} for n, m in _markers(out).items()} == \
        {n: m.to_json() | {"built_on": {}} for n, m in _markers(local).items()}
    assert not list(out.rglob("*.tmp-*"))


def _where(out: Path) -> dict[str, str]:
    return {name: m.built_on.get("ray_node_id", "") for name, m in _markers(out).items()}


def test_shards_land_on_both_worker_nodes_and_match_a_local_build(cluster, workers, ctl, tmp_path, capsys):
    _build(ctl, tmp_path / "local", ExecutorConfig(progress=False))
    assert {m.built_on["host"] for m in _markers(tmp_path / "local").values()} == {socket.gethostname()}
    (ctl / "pace").write_text("0.3")  # long enough that one node cannot take every shard
    _build(ctl, tmp_path / "ray", _on(cluster))
    where = _where(tmp_path / "ray")
    with capsys.disabled():
        print("\nshard -> worker node:", {s: workers_id[:8] for s, workers_id in where.items()})
    assert set(where.values()) == set(workers)  # both workers, never the head
    _assert_same_as_local(tmp_path / "ray", tmp_path / "local")


def test_generate_batch_runs_its_rows_on_the_cluster(cluster, workers, runs, house, tmp_path, capsys):
    out = tmp_path / "out"
    status, _, err = run(capsys, *_args(runs, house, _two_rows(tmp_path, house), out, "--backend", "ray",
                                        "--address", cluster.address))
    assert status == 0, err[-3000:]
    assert set(_summary(out)["status"]) == {"done"}
    for row_id in ("a", "2"):
        assert GENERATED <= {p.name for p in (out / row_id).iterdir()}
    where = _where(out)
    with capsys.disabled():
        print("\ngenerate-batch row shard -> worker node:", {s: n[:8] for s, n in where.items()})
    assert len(where) == 2 and set(where.values()) <= set(workers)


def test_a_crashed_worker_is_retried_a_bounded_number_of_times_and_a_shard_exception_never(driver, workers, ctl,
                                                                                            tmp_path):
    cluster = driver
    calls = lambda shard: len((ctl / f"calls-{shard}").read_text().splitlines())  # noqa: E731
    (ctl / "exit-train-00001-of-00004").touch()  # the worker process dies, once
    (ctl / "raise-train-00002-of-00004").touch()  # the shard's own error, every time
    with pytest.raises(BuildError) as info:
        _build(ctl, tmp_path / "out", _on(cluster))
    assert [(f.shard, f.error) for f in info.value.failures] == [
        ("train-00002-of-00004", "RuntimeError: injected failure in train-00002-of-00004")]
    assert (calls("train-00001-of-00004"), calls("train-00002-of-00004")) == (2, 1)
    assert (tmp_path / "out" / "_complete" / "train-00001-of-00004.json").is_file()

    (ctl / "exit-train-00003-of-00004").touch()
    with pytest.raises(BuildError, match=r"train-00003-of-00004: RuntimeError: lost its worker or node 1 time\(s\), "
                                         r"more than node_retries=0 allows; last: WorkerCrashedError"):
        _build(ctl, tmp_path / "no-retries", _on(cluster, node_retries=0))


def test_a_worker_node_killed_mid_shard_is_replaced_by_the_other_node(driver, workers, ctl, tmp_path, caplog):
    cluster = driver
    _build(ctl, tmp_path / "local", ExecutorConfig(progress=False))
    calls = ctl / f"calls-{STALLED}"
    local_calls = len(calls.read_text().splitlines())
    (ctl / f"stall-{STALLED}").touch()
    killed: dict[str, object] = {}

    def kill_the_stalled_node() -> None:
        try:
            signal = json.loads(wait_for_file(ctl / f"stalled-{STALLED}", timeout=45).read_text())
            # The shard's first table file is in place and the second half-written, marker not yet.
            assert Path(signal["first"]).is_file() and Path(signal["half"]).is_file()
            killed.update(signal)
            cluster.remove_node(workers[signal["node_id"]], allow_graceful=False)  # SIGKILL: raylet and all
        except BaseException as error:  # noqa: BLE001 - re-raised in the test's thread
            killed["error"] = error

    killer = threading.Thread(target=kill_the_stalled_node, daemon=True)
    killer.start()
    started = time.monotonic()
    with caplog.at_level("WARNING", logger="pipelines.build.executor"):
        _build(ctl, tmp_path / "ray", _on(cluster))
    killer.join(timeout=30)
    assert "error" not in killed, killed.get("error")
    assert time.monotonic() - started < 45

    survivor = next(node_id for node_id in workers if node_id != killed["node_id"])
    where = _where(tmp_path / "ray")
    assert where[STALLED] == survivor
    assert set(where.values()) <= set(workers)
    assert len(calls.read_text().splitlines()) - local_calls == 2  # the killed run, then the rebuild
    assert any(f"shard {STALLED} lost its worker or node" in r.getMessage() for r in caplog.records)
    assert not Path(killed["half"]).exists()  # the half-written temporary was removed after the loss
    _assert_same_as_local(tmp_path / "ray", tmp_path / "local")
    plan = json.loads((tmp_path / "ray" / "_plan.json").read_text())["plan_hash"]
    assert all(read_valid_marker(tmp_path / "ray", t.split, t.index, t.count, plan) for t in fake_dataset.tasks(ctl))
    _assert_process_gone(killed["pid"])


def _assert_process_gone(pid: int, timeout: float = 15) -> None:
    """The killed node's worker process exits (it was stalled in a sleep)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.2)
    os.kill(pid, 9)  # our own test's process: do not leave it sleeping
    pytest.fail(f"the killed node's worker {pid} outlived its node")
